# @package _global_
# The patient's own tremor: train and evaluate the controller on the tremor that tremor@virtual_02
# identified (frequencies, harmonic, per-axis torque, axes; ranges sim.tremor.patient_train/test),
# on virtual_02's recordings, for the identified axes (case auto), beside its baseline: the same
# seeds trained in the same batch on the generic ranges (models/auto/generic/), evaluated as
# td7_generic on the same paired episodes of the patient's tremor. The report's tremor section
# shows the two side by side.
#   dvc exp run -S experiment=patient
# Twice the budget (-S train.steps=240000) makes every patient-trained seed reach the same
# compromise (measured: deviation 4.4° -> 2.7°, ≈ 43 % of the tremor-band power removed; docs/tremor.md).
cases: [auto]  # virtual_02's identified axes (SFE-EFE), resolved from processed/tremor/virtual_02.json
sim:
  tremor:
    source: patient
    patient: virtual_02
train:
  subjects: auto  # the patient's own movements: virtual_02 has arm sensors, so its references
  generic_baseline: true
evaluate:
  controllers: [td7, td7_generic, none, oracle, classical]
# The references are to be voluntary motion: below the tremor band, so the patient's own tremor
# (kept by the default 8 Hz low-pass) is not in the trajectory the arm follows.
reference:
  lowpass_hz: 2.5
