# a maneuver list with a misspelled key (amp_dg)
- harmonic-pitch:amp_dg=2,freq_hz=2,duration_s=0.2
