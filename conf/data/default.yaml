# Subjects whose recordings live in raw/<subject>/ (one stage instance each).
# virtual_02 carries tremor (tremor.truth.yaml); virtual_03 is one wrist sensor with tremor (no arm
# sensors: no reference; its tremor from the wrist path, docs/tremor.md)
subjects: [virtual_01, virtual_02, virtual_03]
