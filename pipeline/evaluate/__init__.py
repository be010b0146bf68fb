"""Evaluation: suppression metrics, paired controller comparison, tables, figures.

- ``metrics``      pure numpy/scipy metric functions on one episode's arrays (units in docstrings)
- ``episode``      ``Episode`` (per-step arrays), its metric row, distributions over episodes
- ``controllers``  a trained ``controller.pt`` wrapped as a Controller; clear model errors
- ``rollout``      paired rollouts on the vector environment (same seeds for every controller)
- ``run``          one case end to end: every controller → metrics, series, animation, outputs
- ``report``       Markdown tables beside the paper's figures, PNG figures
- ``dummy``        an untrained ``models/<case>/`` stand-in for tests and smoke runs

Definitions: docs/metrics.md.
"""
