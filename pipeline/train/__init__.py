"""Training: config, the run (envs + batched TD7 + loop + logging), checkpoints, export, a case's outputs.

    from pipeline.train.config import training_params   # params.yaml's sections a run reads, typed once
    from pipeline.train.case import train_case      # one case's seeds -> models/<case>/, dvclive/<case>.json
    from pipeline.train.run import train            # train(case, p, ...): train.seeds of a case -> Outcome
    from pipeline.train.run import Member, train_members   # any (case, seed) members batched together
    from pipeline.train.export import write_model_dir, Controller
    from pipeline.train import state                 # save / load full training state
"""
