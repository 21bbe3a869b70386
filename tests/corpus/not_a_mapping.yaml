# a run config that is a list, not a mapping
- name: list
