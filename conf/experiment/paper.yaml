# @package _global_
# The paper's full budget (a GPU or a cluster): all 15 tremor cases, 6e6 steps each.
cases: [SFE, SAA, SEIR, EFE, SFE-SAA, SFE-SEIR, SFE-EFE, SAA-SEIR, SAA-EFE, SEIR-EFE,
        SFE-SAA-SEIR, SFE-SAA-EFE, SFE-SEIR-EFE, SAA-SEIR-EFE, SFE-SAA-SEIR-EFE]
