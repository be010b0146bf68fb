"""Evaluation: suppression metrics, paired controller comparison, tables, figures.

- ``metrics``      metric functions on one episode's arrays (units in docstrings), on the estimators
                   of ``pipeline.signal``
- ``episode``      ``Episode`` (per-step arrays), its metric row, distributions over episodes
- ``controllers``  a trained ``controller.pt`` wrapped as a Controller; clear model errors
- ``rollout``      paired rollouts on the vector environment (same seeds for every controller)
- ``run``          one case end to end: every controller (TD7: every training seed) → metrics,
                   statistics, series, animation, outputs
- ``stats``        IQM with stratified-bootstrap CIs, probability of improvement, performance
                   profiles across seeds × episodes (rliable's estimators)
- ``report``       Markdown tables beside the paper's figures, PNG figures
- ``curves``       the report's training-curve section (dvclive)
- ``provenance``   the report's header: configuration, git revision, differences from experiment=paper_full

Definitions: docs/metrics.md.
"""
