"""A ULog's motor commands, value by value, against PX4's rules computed here from pyulog's raw data.

What docs/logs.md and ``FlightLog.motors`` state, recomputed independently of the reader:

* ``actuator_motors.control[i]`` (where logged) is the thrust set-point; the command is the
  ``u >= 0`` with ``f u^2 + (1 - f) u = control`` and ``f = THR_MDL_FAC`` (0 where absent);
* otherwise ``actuator_outputs.output[c]`` is PWM (us): ``u = (pwm - MIN) / (MAX - MIN)``,
  clipped at 0 below (a disarmed output), with the log's ``PWM_MAIN_MINn``/``MAXn`` (both set,
  ``0 < MIN < MAX``), else ``PWM_MAIN_MIN``/``MAX``, else 1000/2000 us, on the channel ``c``
  that ``PWM_MAIN_FUNCc+1 = 100 + motor`` names (else the first channels in order);
* the topic's instance 0, in time order.

The shipped logs hold most of these cases (``sample_logging_tagged_and_default_params.ulg`` has
``PWM_MAIN_MIN/MAX`` = 1075/1950; two logs hold a second instance of ``actuator_outputs``);
the rest are the shipped ``sample_px4_events.ulg`` with other parameters set on the loaded log
(``THR_MDL_FAC``, per-channel limits, a permuted output-function table), as another PX4 would
have logged them. Every test skips where ../shared is absent.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pyulog")

from logsynth import ALL_LOGS, EVENTS, NO_LOGS, ULOG_DIR, quiet_log  # noqa: E402

from pushsafe.logs.ulog import ULogNames  # noqa: E402

pytestmark = [pytest.mark.shared, pytest.mark.skipif(not ULOG_DIR.is_dir(), reason=NO_LOGS)]

N = 4
TAGGED = ULOG_DIR / "sample_logging_tagged_and_default_params.ulg"


# -- PX4's rules, written from docs/logs.md and PX4's parameter reference ----------------------
def raw_topic(path, topic):
    """``(t s, {field: float64 values})`` of instance 0 of ``topic``, from pyulog, time-sorted."""
    from pyulog import ULog

    (d,) = [d for d in ULog(str(path)).data_list if d.name == topic and d.multi_id == 0]
    order = np.argsort(d.data["timestamp"], kind="stable")
    return d.data["timestamp"][order] * 1e-6, {
        k: np.asarray(v, float)[order] for k, v in d.data.items()
    }


def pwm_limits(params, channel):
    n = channel + 1
    for lo_key, hi_key in (
        (f"PWM_MAIN_MIN{n}", f"PWM_MAIN_MAX{n}"),
        ("PWM_MAIN_MIN", "PWM_MAIN_MAX"),
    ):
        if lo_key in params and hi_key in params and 0 < params[lo_key] < params[hi_key]:
            return float(params[lo_key]), float(params[hi_key])
    return 1000.0, 2000.0


def motor_channels(params, n):
    by_motor = {}
    for key, value in params.items():
        if key.startswith("PWM_MAIN_FUNC") and key[len("PWM_MAIN_FUNC") :].isdigit():
            if 1 <= int(value) - 100 <= n:
                by_motor[int(value) - 100] = int(key[len("PWM_MAIN_FUNC") :]) - 1
    return [by_motor[m] for m in range(1, n + 1)] if by_motor else list(range(n))


def from_pwm(params, fields):
    cols = []
    for c in motor_channels(params, N):
        lo, hi = pwm_limits(params, c)
        cols.append(np.maximum((fields[f"output[{c}]"] - lo) / (hi - lo), 0.0))
    return np.column_stack(cols)


def from_thrust_setpoint(f, fields):
    s = np.column_stack([fields[f"control[{i}]"] for i in range(N)]).astype(float)
    if f == 0:
        return s
    # the positive root of f u^2 + (1 - f) u - s = 0, the schoolbook way
    return (-(1 - f) + np.sqrt((1 - f) ** 2 + 4 * f * s)) / (2 * f)


# -- the shipped logs, as they are ------------------------------------------------------------
@pytest.mark.parametrize("path", ALL_LOGS, ids=lambda p: p.name)
def test_every_shipped_log_s_commands_are_px4_s(path):
    log = quiet_log(path)
    params = dict(log.parameters)
    m = log.motors(N)
    if log.has("actuator_motors"):
        t, fields = raw_topic(path, "actuator_motors")
        want = from_thrust_setpoint(float(params.get("THR_MDL_FAC", 0.0)), fields)
        assert "actuator_motors" in m.source
    else:
        t, fields = raw_topic(path, "actuator_outputs")
        want = from_pwm(params, fields)
        assert "actuator_outputs" in m.source
    np.testing.assert_array_equal(m.t, t)
    assert m.u.shape == want.shape
    np.testing.assert_allclose(m.u, want, rtol=1e-12, atol=1e-12, equal_nan=True)


def test_the_log_s_own_pwm_limits_are_read():
    """The tagged log sets PWM_MAIN_MIN/MAX = 1075/1950; its motors never ran (900 us)."""
    log = quiet_log(TAGGED)
    assert (log.parameters["PWM_MAIN_MIN"], log.parameters["PWM_MAIN_MAX"]) == (1075, 1950)
    m = log.motors(N)
    assert "limits PWM_MAIN_MIN/MAX" in m.source
    _, fields = raw_topic(TAGGED, "actuator_outputs")
    assert np.all(fields["output[0]"] == 900.0) and np.all(m.u == 0.0)  # disarmed reads 0


@pytest.mark.parametrize("limits", [(1075, 1950), (1050, 2000)])
def test_global_pwm_limits_scale_a_flight_s_outputs(limits):
    """The shipped SITL flight's PWM, under the tagged log's limits and under others."""
    lo, hi = limits
    log = quiet_log(EVENTS, names=ULogNames(motors="absent_topic"))
    log.ulog.initial_parameters.update(PWM_MAIN_MIN=lo, PWM_MAIN_MAX=hi)
    m = log.motors(N)
    assert "limits PWM_MAIN_MIN/MAX" in m.source
    _, fields = raw_topic(EVENTS, "actuator_outputs")
    pwm = np.column_stack([fields[f"output[{i}]"] for i in range(N)])
    np.testing.assert_allclose(m.u, np.maximum((pwm - lo) / (hi - lo), 0.0), rtol=1e-12)
    flying = np.all(pwm > max(lo, 1000) + 50, axis=1)
    assert flying.sum() > 100  # real commands, not only stopped motors
    default = (pwm[flying] - 1000.0) / 1000.0
    assert np.max(np.abs(m.u[flying] - default)) > 0.01  # the limits change the commands


def test_a_second_instance_is_not_read():
    """Where two ``actuator_outputs`` instances are logged, the commands are instance 0's."""
    from pyulog import ULog

    for path in ALL_LOGS:
        datasets = [d for d in ULog(str(path)).data_list if d.name == "actuator_outputs"]
        if len({d.multi_id for d in datasets}) < 2:
            continue
        m = quiet_log(path).motors(N)
        t0, _ = raw_topic(path, "actuator_outputs")
        (one,) = [d for d in datasets if d.multi_id == 1]
        t1 = np.sort(one.data["timestamp"]) * 1e-6
        np.testing.assert_array_equal(m.t, t0)
        assert t0.shape != t1.shape or not np.array_equal(t0, t1)


# -- the shipped PX4 log with other parameters ------------------------------------------------
@pytest.mark.parametrize("f", [0.3, 0.65, 1.0])
def test_actuator_motors_go_through_the_log_s_thrust_model(f):
    log = quiet_log(EVENTS)
    log.ulog.initial_parameters["THR_MDL_FAC"] = f
    m = log.motors(N)
    assert f"THR_MDL_FAC = {f:g} (from the log)" in m.source
    t, fields = raw_topic(EVENTS, "actuator_motors")
    want = from_thrust_setpoint(f, fields)
    np.testing.assert_allclose(m.u, want, rtol=1e-12, atol=1e-15, equal_nan=True)
    # and forward: PX4's model of the command gives back the logged set-point
    share = np.column_stack([fields[f"control[{i}]"] for i in range(N)])
    flying = np.all(share > 0.05, axis=1)
    assert flying.sum() > 100
    u = m.u[flying]
    np.testing.assert_allclose(f * u**2 + (1 - f) * u, share[flying], rtol=1e-12)
    assert np.all(u > share[flying])  # a convex thrust curve needs more command than thrust


def test_outputs_follow_the_output_functions_and_each_channel_s_limits():
    log = quiet_log(EVENTS, names=ULogNames(motors="absent_topic"))
    p = log.ulog.initial_parameters
    # motor 1 on output 3, motor 3 on output 1; output 2 with limits of its own, which
    # come before the global ones; output 4's unset (-1): the global ones
    p["PWM_MAIN_FUNC1"], p["PWM_MAIN_FUNC3"] = 103, 101
    p["PWM_MAIN_MIN"], p["PWM_MAIN_MAX"] = 1050, 2000
    p["PWM_MAIN_MIN2"], p["PWM_MAIN_MAX2"] = 1100, 1900
    p["PWM_MAIN_MIN4"], p["PWM_MAIN_MAX4"] = -1, -1
    m = log.motors(N)
    assert "output functions" in m.source and "per-channel limits" in m.source
    t, fields = raw_topic(EVENTS, "actuator_outputs")
    want = from_pwm(dict(p), fields)
    np.testing.assert_array_equal(m.t, t)
    np.testing.assert_allclose(m.u, want, rtol=1e-12)
    assert motor_channels(dict(p), N) == [2, 1, 0, 3]
    pwm = np.column_stack([fields[f"output[{i}]"] for i in range(N)])
    flying = np.all(pwm > 1150, axis=1)
    assert flying.sum() > 100
    np.testing.assert_allclose(m.u[flying, 0], (pwm[flying, 2] - 1050) / 950, rtol=1e-12)
    np.testing.assert_allclose(m.u[flying, 1], (pwm[flying, 1] - 1100) / 800, rtol=1e-12)
    np.testing.assert_allclose(m.u[flying, 3], (pwm[flying, 3] - 1050) / 950, rtol=1e-12)
