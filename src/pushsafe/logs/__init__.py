"""Flight logs: read PX4 ULog files and force/torque records, identify, validate.

Everything here needs the ``logs`` extra (``pip install 'pushsafe[logs]'``:
pyulog, rosbags); the imports happen inside the functions, so
``import pushsafe`` works without it.

Modules
-------
series
    The time-series containers (:class:`Attitude`, :class:`WrenchSeries`,
    :class:`Motors`) and the quaternion-to-roll convention.
ulog
    PX4 ULog reader (:class:`FlightLog`).
wrench
    ``geometry_msgs/msg/WrenchStamped`` from ROS 1 / ROS 2 bags, CSV files;
    attitude from a bag or CSV.
identify
    ``C_h`` / ``T_max`` from a hover flight, rotor layout from ``CA_ROTOR*``.
validate
    Contact windows, measured vs predicted ``f_e`` and rotor commands.
report
    The figure and the Markdown report of a validation.
writers
    Write episodes (MCAP bag, CSV) in the formats the readers accept.
"""

from ..geometry import quat_to_roll
from .series import Attitude, LogWarning, Motors, WrenchSeries

__all__ = ["Attitude", "LogWarning", "Motors", "WrenchSeries", "quat_to_roll"]
