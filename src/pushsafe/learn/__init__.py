"""Learn the vehicle from its own flights, and predict a saturation before flying it.

``pushsafe learn`` reads flown cases (:mod:`.flights`), fits the statics'
per-rotor thrusts to the logged rotor commands and the outcomes to get a
posterior over the thrust ceiling and each rotor's, the thrust curve, the CoM
offset and the noise (:mod:`.model`, from the prior of :mod:`.prior`), checks
that the logs fit it (:class:`FitCheck`), and predicts every remaining case's
critical rotor's command and P(failure) against the control
headroom the simulator measures (:mod:`.headroom`). The method is written
out in :mod:`.model` and ``docs/learning.md``. :mod:`.rehearse` flies a
campaign against a vehicle other than the belief, learning after each
flight (``campaign --truth --learn``).

>>> from pushsafe.learn import learn, read_flights          # doctest: +SKIP
>>> lv = learn(read_flights("pushsafe-campaign"), platform)  # doctest: +SKIP
>>> lv.predict([(60, 15)])[0].p_failure                      # doctest: +SKIP
"""

from __future__ import annotations

from .flights import Flight, FlightLogs, Window, WindowSettings, read_flights, read_windows
from .headroom import Headroom, measure_headroom
from .model import CasePrediction, LearnedVehicle, Quantity, WindowFit, learn
from .prior import PARAMETERS, Prior, PriorTerm, default_prior, load_prior
from .result import FitCheck, beyond_measured, prequential_fit

__all__ = [
    "PARAMETERS",
    "CasePrediction",
    "FitCheck",
    "Flight",
    "FlightLogs",
    "Headroom",
    "LearnedVehicle",
    "Prior",
    "PriorTerm",
    "Quantity",
    "Window",
    "WindowFit",
    "WindowSettings",
    "beyond_measured",
    "default_prior",
    "learn",
    "load_prior",
    "measure_headroom",
    "prequential_fit",
    "read_flights",
    "read_windows",
]
