# Tremor identification (stage tremor@<subject>; pipeline/tremor/identify.py:
# TremorIdentificationConfig, its types and checks; the values live here). Schema of its output: docs/tremor.md.
band_hz: [3.0, 13.0]           # tremor band, Hz
min_duration_s: 3.0            # a recording shorter than this is an error, s
welch_segment_s: 4.0           # Welch segment length (shorter recordings: one segment), s
frequency_step_hz: 0.02        # spectrum grid (zero padding), Hz
fundamental_halfwidth_hz: 1.0  # band around the dominant frequency whose envelope is the amplitude, Hz
harmonic_search_hz: 0.6        # the harmonic is sought within this of twice the fundamental, Hz
active_fraction: 0.2           # tremor on: envelope above this x its 95th percentile ...
active_erode_s: 0.5            # ... less this at each edge of the stretches, s
min_amplitude_deg: 0.4         # smaller amplitudes are not tremor ("no tremor found"), deg
min_peak_ratio: 10.0           # ... nor a spectral peak lower than this x the band's median PSD
spectrum_max_hz: 20.0          # the JSON's spectrum runs from 0 to this, Hz
envelope_step_s: 0.25          # the JSON's per-recording envelope is sampled at this step, s
wrist:                         # one wrist-worn sensor (pipeline/tremor/wrist.py: WristTremorConfig)
  window_s: 4.0                # analysis window, s
  rest_band_hz: [0.5, 3.0]     # the voluntary movement's band of the gyro, Hz
  rest_max_power_deg2_s2: 50.0 # at rest: the gyro's power in rest_band_hz at most this, (deg/s)^2
  gravity_lowpass_hz: 1.0      # the gravity cue: the acceleration low-passed at this, Hz
  rest_max_tilt_deg: 10.0      # at rest: gravity's direction within this of its window mean, deg
  edge_guard_hz: 1.0           # a tremor peak stands above the spectrum this far below the band, Hz
  envelope_pad_s: 2.0          # each window's envelope is filtered with this much context, s
  modulation_min_s: 8.0        # the modulation frequency is measured on tremor stretches this long, s
  modulation_band_hz: [0.05, 1.5]  # ... as the envelope's spectral peak in this band, Hz
