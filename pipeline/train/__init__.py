"""Training stage machinery: config, the run (env + TD7 + loop + logging), checkpoints, export.

    from pipeline.train.run import train            # train(case, params, ...) -> Outcome
    from pipeline.train.export import write_model_dir, Controller
    from pipeline.train import state                 # save / load full training state
"""
