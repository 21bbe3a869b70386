# a maneuver list with a broken mapping on line 3
- name: a
  spec: {kind: harmonic-pitch, amp_deg: 2
