# a maneuver with a negative duration
- harmonic-pitch:amp_deg=2,freq_hz=2,duration_s=-1
