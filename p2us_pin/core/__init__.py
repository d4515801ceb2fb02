"""The core of p2us-pin: it names no paper and no robot family.

Layers inside the core, bottom up: :mod:`.errors`; model loading (:mod:`.urdf_io`, :mod:`.loading`);
constraints (:mod:`.constraints`), the robot (:mod:`.robot`, :mod:`.terms`, :mod:`.limbs`,
:mod:`.workspace`); actuation and simulation (:mod:`.actuation`, :mod:`.simulate`); trajectories and
references (:mod:`.trajectory`, :mod:`.references`); metrics (:mod:`.metrics`); results, plots,
report and scene (:mod:`.results`, :mod:`.plots`, :mod:`.report`, :mod:`.scene`, :mod:`.outputs`);
configs (:mod:`.config`); registries and kinds (:mod:`.registry`, :mod:`.kinds`); the run pipeline and
its executors (:mod:`.pipeline`); the generic ``tracking`` kind (:mod:`.tracking`) and gain tuning
(:mod:`.tuning`). See ``docs/architecture.md``.
"""
