# The malformed-input corpus (issue 6). Each case is one bad input and the words its error must
# contain; tests/test_robustness.py feeds it to every CLI command that takes that kind of input and
# checks: exit code 2, one line on stderr naming the file (and column and line where there is one),
# no traceback, and no output written.
#
# as: which commands get it
#   loads       evaluate --data DIR, and train with the folder as its training data
#   motion      predict --motion FILE
#   spec        simulate --maneuver SPEC, predict --maneuver SPEC
#   maneuvers   simulate --maneuvers FILE, and train with the file as its training maneuvers
#   config      train --config FILE
#   checkpoint  predict --checkpoint, evaluate --checkpoint, and train with it as fusion.secondary
# file: a file or folder here; make: a checkpoint the test derives from a freshly trained one.

- {id: missing-column, file: missing_column.csv, as: [loads], expect: ["missing_column.csv", "column 'Cm'", "line 4", "missing required column"]}
- {id: misspelled-column, file: misspelled_column.csv, as: [loads, motion], expect: ["misspelled_column.csv", "column 'h_m'", "line 4", "did you mean 'h_m'"]}
- {id: non-numeric-cell, file: non_numeric.csv, as: [loads, motion], expect: ["non_numeric.csv", "column 'theta_deg'", "line 12", "not a number: 'twelve'"]}
- {id: nan-cell, file: nan_cell.csv, as: [loads, motion], expect: ["nan_cell.csv", "column 'theta_deg'", "line 10", "not finite"]}
- {id: inf-load, file: inf_load.csv, as: [loads], expect: ["inf_load.csv", "column 'CN'", "line 14", "not finite"]}
- {id: empty-file, file: empty.csv, as: [loads, motion], expect: ["empty.csv", "empty file"]}
- {id: header-only, file: header_only.csv, as: [loads, motion], expect: ["header_only.csv", "line 4", "header only"]}
- {id: duplicate-time, file: duplicate_time.csv, as: [loads, motion], expect: ["duplicate_time.csv", "column 't_s'", "line 17", "duplicate time"]}
- {id: decreasing-time, file: decreasing_time.csv, as: [loads, motion], expect: ["decreasing_time.csv", "column 't_s'", "line 17", "time decreases"]}
- {id: non-uniform-step, file: nonuniform_step.csv, as: [loads, motion], expect: ["nonuniform_step.csv", "column 't_s'", "line 25", "non-uniform time step"]}
- {id: radians-in-degrees, file: radians_in_degrees.csv, as: [loads], expect: ["radians_in_degrees.csv", "column 'theta_deg'", "theta looks like radians"]}
- {id: radians-in-a-rate-column, file: radians_rate_column.csv, as: [loads, motion], expect: ["radians_rate_column.csv", "column 'theta_dot_degps'", "not in degrees"]}
- {id: absurd-load, file: absurd_load.csv, as: [loads], expect: ["absurd_load.csv", "column 'CN'", "line 20", "not an airfoil load coefficient"]}
- {id: absurd-plunge, file: absurd_plunge.csv, as: [loads, motion], expect: ["absurd_plunge.csv", "column 'h_m'", "line 9", "exceeds 1000 chords"]}
- {id: blank-line, file: blank_line.csv, as: [loads, motion], expect: ["blank_line.csv", "line 15", "blank line inside the data"]}
- {id: ragged-row, file: ragged_row.csv, as: [loads, motion], expect: ["ragged_row.csv", "line 11", "3 values where the header has 5 columns"]}
- {id: bad-header-value, file: bad_header.csv, as: [loads, motion], expect: ["bad_header.csv", "line 1", "'mach' = 'fast' is not a number"]}
- {id: duplicate-column, file: duplicate_column.csv, as: [loads, motion], expect: ["duplicate_column.csv", "column 'CN'", "line 4", "column appears twice"]}
- {id: mixed-mach, file: mixed_mach, as: [loads], expect: ["mixed_mach/b.csv", "mixed mach in one dataset", "mixed_mach/a.csv"]}
- {id: mixed-chord, file: mixed_chord, as: [loads], expect: ["mixed_chord/b.csv", "mixed chord_m in one dataset"]}
- {id: shorter-than-lag-order, file: short_motion.csv, as: [loads, motion], expect: ["short_motion.csv", "fewer than the lag order"]}
- {id: loads-where-motion-expected, file: loads_only.csv, as: [motion], expect: ["loads_only.csv", "column 'theta_deg'", "this looks like a file of loads only"]}
- {id: motion-where-loads-expected, file: motion_only.csv, as: [loads], expect: ["motion_only.csv", "column 'CN'", "this looks like a motion file"]}
- {id: unknown-maneuver-kind, spec: "harmonic-pich:amp_deg=2,freq_hz=2,duration_s=0.2", as: [spec], expect: ["--maneuver", "unknown kind 'harmonic-pich'", "did you mean 'harmonic-pitch'"]}
- {id: unknown-maneuver-key, spec: "harmonic-pitch:amp_dg=2,freq_hz=2,duration_s=0.2", as: [spec], expect: ["--maneuver", "unknown key 'amp_dg'", "did you mean 'amp_deg'"]}
- {id: bad-maneuver-value, spec: "harmonic-pitch:amp_deg=2,freq_hz=2,duration_s=-1", as: [spec], expect: ["--maneuver", "duration must be positive"]}
- {id: maneuver-list-unknown-kind, file: maneuvers_unknown_kind.yaml, as: [maneuvers], expect: ["maneuvers_unknown_kind.yaml", "item 2", "did you mean 'harmonic-pitch'"]}
- {id: maneuver-list-unknown-key, file: maneuvers_unknown_key.yaml, as: [maneuvers], expect: ["maneuvers_unknown_key.yaml", "item 1", "did you mean 'amp_deg'"]}
- {id: maneuver-list-bad-yaml, file: maneuvers_bad_yaml.yaml, as: [maneuvers], expect: ["maneuvers_bad_yaml.yaml", "line 4", "bad YAML"]}
- {id: maneuver-name-escapes, file: maneuvers_escape.yaml, as: [maneuvers], expect: ["maneuvers_escape.yaml", "item 1", "'../../escaped'", "it names a file"]}
- {id: maneuver-list-bad-value, file: maneuvers_bad_value.yaml, as: [maneuvers], expect: ["maneuvers_bad_value.yaml", "item 1", "duration must be positive"]}
- {id: config-bad-yaml, file: bad_yaml.yaml, as: [config], expect: ["bad_yaml.yaml", "line 5", "bad YAML"]}
- {id: config-unknown-key, file: unknown_key.yaml, as: [config], expect: ["unknown_key.yaml", "unknown key 'model.n_center'", "did you mean 'n_centers'"]}
- {id: config-unknown-section, file: unknown_section.yaml, as: [config], expect: ["unknown_section.yaml", "unknown key 'trainig'", "did you mean 'training'"]}
- {id: config-bad-value, file: bad_value.yaml, as: [config], expect: ["bad_value.yaml", "model.n_lags must be a positive integer", "'four'"]}
- {id: config-not-a-mapping, file: not_a_mapping.yaml, as: [config], expect: ["not_a_mapping.yaml", "the top level must be a mapping"]}
- {id: checkpoint-truncated, make: truncated, as: [checkpoint], expect: ["truncated.pt", "truncated or corrupted"]}
- {id: checkpoint-newer-version, make: newer-version, as: [checkpoint], expect: ["newer-version.pt", "is newer than this rbfnet understands", "upgrade rbfnet"]}
- {id: checkpoint-plain-tensor, make: plain-tensor, as: [checkpoint], expect: ["plain-tensor.pt", "not an rbfnet checkpoint"]}
- {id: checkpoint-is-a-csv, make: csv, as: [checkpoint], expect: ["csv.pt", "not an rbfnet checkpoint"]}
- {id: checkpoint-random-bytes, make: random-bytes, as: [checkpoint], expect: ["random-bytes.pt", "not an rbfnet checkpoint"]}
- {id: checkpoint-incomplete, make: incomplete, as: [checkpoint], expect: ["incomplete.pt", "incomplete or inconsistent checkpoint"]}
- {id: checkpoint-runs-code, make: pickle-code, as: [checkpoint], expect: ["pickle-code.pt", "refused", "could run code"]}
- {id: checkpoint-missing, make: missing, as: [checkpoint], expect: ["missing.pt", "no such checkpoint file"]}
