"""Studies over many runs: the accuracy-cost study, and the experiments built on sweeps of runs.

``accuracy/`` is the accuracy-cost study (``tubedem study accuracy``): each numerical knob swept on
its own, every run timed and scored, the cheapest setting per accuracy level recommended. Beside it
the experiments, each a module: ``sweep`` (any scene keys over values and seeds, on an executor:
``tubedem sweep``), ``law`` (the DEM compaction law from slow runs: ``tubedem law``), ``rate_law``
(the law against strain rate from uniaxial-strain cells), ``hugoniot`` (Us-up, the jump conditions,
the continuum shock and the budget of the gap: ``tubedem hugoniot``), ``compare`` (two runs or sweeps
against each other), ``predict`` (a run against the continuum calibrated on it: ``tubedem theory
predict``) and ``regime`` (the leading shock's regime under wall friction, Hill & Kapila section 4.3).
The scene-text helpers they share are in :mod:`tubedem.scenetext`.
"""
