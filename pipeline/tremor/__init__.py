"""The patient's own tremor: identification from full-rate joint angles (``identify``, on the angles of
``angles`` and the body of ``body``; a subject's document: ``subject``), the wrist tremor of a wrist
sensor (``wrist``), the report's section (``section``). Schema of the stage's output: docs/tremor.md."""
