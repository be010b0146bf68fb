# @package _global_
# A wrist-only patient's tremor: train and evaluate the controller on the tremor that the wrist path
# of tremor@virtual_03 identified from its one wrist sensor (frequency, harmonic, amplitude of the
# wrist's angular rate, modulation; docs/tremor.md), placed on sim.tremor.patient_axes (empty: the
# environment's sim.env.tremor_axes, EFE) with the joint torque that makes the simulated wrist
# sensor's rate the recorded one (docs/model.md §4.2). virtual_03 has no arm sensors, so no
# references of its own: train.subjects auto takes the fallback set (endrei2025 where imported and
# in data.subjects, else virtual_01). Beside it, the same seeds trained in the same batch on the
# generic ranges (models/auto/generic/), evaluated as td7_generic on the same paired episodes of the
# patient's tremor; the report's tremor section shows the two side by side.
#   dvc exp run -S experiment=wrist_patient
cases: [auto]  # virtual_03's tremor on sim.tremor.patient_axes (empty: sim.env.tremor_axes = EFE)
sim:
  tremor:
    source: patient
    patient: virtual_03
    patient_axes: ""
train:
  subjects: auto  # virtual_03 has no arm sensors: the fallback set's references
  generic_baseline: true
evaluate:
  controllers: [td7, td7_generic, none, oracle, classical]
