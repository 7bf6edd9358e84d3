"""Every figure pushsafe draws, on one matplotlib setup (:mod:`pushsafe.viz._mpl`).

Each figure function takes a result object (or the platform it describes) and
a path, and returns the files written. Results offer ``.plot()``, which
delegates here (as python-control's ``TimeResponseData.plot``). The model
layer never imports this package at import time.

- :mod:`pushsafe.viz.model`: Fig. "fe", Fig. "zones", Fig. "evaluation", the envelope map.
- :mod:`pushsafe.viz.episode`: Fig. "plots" of a simulated push.
- :mod:`pushsafe.viz.validation`: a flight against the model.
- :mod:`pushsafe.viz.sweep`: P(failure) over (beta0, phi0) and against lambda.
"""

__all__ = ["episode", "model", "sweep", "validation"]
