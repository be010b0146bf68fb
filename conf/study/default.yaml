# The tremor-case study (pipeline/study/config.py: StudyConfig: types and checks; the values are here).
# One stage `study@<mode>` per observation mode: every case × train.seeds trained in `workers`
# processes, each one batched agent over its share of the cases, then evaluated against the
# baselines on the paired test episodes. experiment=study runs it (docs/study.md).
observations: []        # paper | sensor (sim.env.observation.mode); empty: no study stage
cases: [SFE, SAA, SEIR, EFE, SFE-SAA, SFE-SEIR, SFE-EFE, SAA-SEIR, SAA-EFE, SEIR-EFE,
        SFE-SAA-SEIR, SFE-SAA-EFE, SFE-SEIR-EFE, SAA-SEIR-EFE, SFE-SAA-SEIR-EFE]
workers: 2              # processes per observation mode, one torch thread each (this machine: 2 cores)
animate: false          # arm.gif per case (≈ 5 s of CPU each)
beyond: true            # also evaluate on sim.randomisation.beyond, ranges wider than the test ranges
