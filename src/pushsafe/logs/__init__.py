"""Flight logs: read PX4 ULog files and force/torque records, identify, validate.

Everything here needs the ``logs`` extra (``pip install 'pushsafe[logs]'``:
pyulog, rosbags); those two are imported inside the functions that read
(:func:`pushsafe.errors.require`), so ``import pushsafe`` works without them.

Modules
-------
series
    The time-series containers (:class:`Attitude`, :class:`WrenchSeries`,
    :class:`Motors`) and the quaternion-to-roll convention.
sources
    The :class:`~.sources.LogSource` interface and ``open_source`` (a reader by file kind).
ulog
    PX4 ULog reader (:class:`~.ulog.FlightLog`).
wrench
    ``geometry_msgs/msg/WrenchStamped`` from ROS 1 / ROS 2 bags, CSV files;
    attitude from a bag or CSV.
reader_template
    A minimal, working log reader (a NumPy ``.npz`` file) to copy for a new format.
options
    The option values (sensor mapping, window thresholds) and their text parsers.
windows
    Quasi-static contact windows, hover windows and the common clock of a flight.
validate
    Measured vs predicted ``f_e`` and rotor commands (:class:`~.validate.Validation`).
hover
    ``C_h`` / ``T_max`` from a hover flight.
geometry
    Rotor layout from ``CA_ROTOR*`` as a platform TOML.
report
    The tables and the Markdown report of the results (figures: :mod:`pushsafe.viz.validation`).
writers
    Write episodes (MCAP bag, CSV) in the formats the readers accept.
"""

from ..geometry import quat_to_roll
from .series import Attitude, LogWarning, Motors, WrenchSeries

__all__ = ["Attitude", "LogWarning", "Motors", "WrenchSeries", "quat_to_roll"]
