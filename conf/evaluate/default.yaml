# Evaluation (pipeline/evaluate/config.py: EvaluateConfig: types and checks; the values are here).
# Every controller runs the same seeds (seed + episode), so it meets the same tremor, anatomy and
# actuator realisations: comparisons are paired. Ranges "test" = docs/model.md §4's out-of-distribution column.
episodes_per_recording: 2     # per reference recording; experiment=paper: 100
controllers: [td7, none, oracle, classical]
seed: 10000
ranges: test
tremor_band_hz: [3.0, 13.0]   # tremor suppression = power of the joint deviation in this band
voluntary_cutoff_hz: 2.0      # interference = RMS of the deviation below this frequency (deg)
welch_segment: 128            # samples per Welch segment (3.2 s at 40 Hz)
plot_episode: 0               # the episode whose per-step series go to plots/<case>/
bootstrap_reps: 2000          # stratified-bootstrap replicates per 95 % confidence interval (docs/metrics.md)
gif_frames: 80                # animation length in control steps (0: none)
gif_width: 640                # px: two arm panels side by side over the tremor-axis traces
gif_height: 480
gif_fps: 20                   # 20 fps of 40 Hz steps: half speed
