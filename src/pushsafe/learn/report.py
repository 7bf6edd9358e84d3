"""The learned vehicle's table and files: ``learned.toml``, ``learned-uncertainty.toml``, and back.

Files of ``pushsafe learn --out DIR`` (all or nothing):

``learned.toml``
    A platform file: the belief with the posterior means of the ceiling, the
    curve and the CoM offset (loads with :func:`pushsafe.platform.load_platform`).
``learned-uncertainty.toml``
    An uncertainty file for ``--uncertainty`` with ``--platform learned.toml``
    (see :meth:`.model.LearnedVehicle.to_uncertainty`).
``posterior.csv``
    The equal-weight posterior draws, one column per quantity of
    :data:`~.prior.PARAMETERS` (the scale is over the belief's ``T_max``; ``rotor_i``
    are the standardised rotor factors, see :mod:`.prior`).
``learn.json``
    Everything the table says, and what :func:`read_learned` needs.
``learn.png``
    The figure (:func:`pushsafe.viz.learn.learn_figure`).
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np

from .._util import atomic_write, json_ready, prepare_out_dir, staged_dir
from ..errors import InputFileError, PushsafeError
from ..outcomes import Outcome
from ..platform import Platform, load_platform
from ..sampling import to_toml
from .flights import Flight, FlightLogs, Window
from .forward import flight_unused
from .headroom import Headroom
from .prior import PARAMETERS, Prior, PriorTerm

__all__ = [
    "FILES",
    "learn_table",
    "platform_toml",
    "predictions_table",
    "read_learned",
    "write_learned",
]

FILES = {
    "platform": "learned.toml",
    "uncertainty": "learned-uncertainty.toml",
    "posterior": "posterior.csv",
    "json": "learn.json",
    "figure": "learn.png",
}


def _f(v, nd=3) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{v:.{nd}f}"


def _g(v: float) -> str:
    return repr(float(v))


def platform_toml(p: Platform, header: str = "") -> str:
    """A platform file (TOML) for ``p`` that :func:`~pushsafe.platform.load_platform` reads back."""
    lines = [f"# {x}" for x in header.splitlines()] if header else []
    lines.append(f"name = {json.dumps(p.name)}")
    lines.append(f"g = {_g(p.g)}")
    lines += ["", "[vehicle]", f"mass = {_g(p.mass)}"]
    if getattr(p, "com_offset", None) is not None:
        lines.append(f"com_offset = {_g(p.com_offset)}   # m, along body y towards the surface")
    if p.lever_arm is None:
        for r in p.rotors:
            lines += [
                "",
                "[[vehicle.rotors]]",
                f"px = {_g(r.px)}",
                f"py = {_g(r.py)}",
                f"km = {_g(r.km)}",
            ]
    else:
        lines.append(f"lever_arm = {_g(p.lever_arm)}")
    lines += ["", "[manipulator]", f"mass = {_g(p.m_e)}", f"b1 = {_g(p.b1)}", f"b2 = {_g(p.b2)}"]
    lines += ["", "[thrust]", f"max_per_rotor = {_g(p.t_max)}", f"min_per_rotor = {_g(p.t_min)}"]
    curve = getattr(p, "thrust_curve", None)
    if curve is not None:
        lines.append(f"curve = {_g(getattr(curve, 'k', curve))}   # T/T_max = (1 - k) u + k u^2")
    s = p.simulation
    lines += ["", "[simulation]", f"inertia = [{', '.join(_g(v) for v in s.inertia)}]"]
    if s.tip_distance is not None:
        lines.append(f"tip_distance = {_g(s.tip_distance)}")
    lines.append(f"motor_time_constant = {_g(s.motor_time_constant)}")
    return "\n".join(lines) + "\n"


def learn_table(lv, predictions: Sequence = ()) -> str:
    """The text of ``pushsafe learn``: learned quantities, flown cases, predictions."""
    q = lv.quantities()
    nw = sum(len(f.windows or ()) for f in lv.flights)
    lines = [
        f"Learned {lv.platform.name} from {len(lv.flights)} flown case(s), {nw} window(s); "
        f"belief {lv.platform.source} (T_max {lv.platform.t_max:g} N); prior {lv.prior.source}",
        f"method: {lv.method}",
        lv.headroom.describe(),
        "",
    ]
    rows = [("quantity", "unit", "prior mean [95 %]", "posterior mean [95 %]", "")]
    nd = {"max_per_rotor": 3, "thrust_scale": 3, "thrust_curve": 3, "com_offset_y": 4}
    for name, v in q.items():
        d = 3 if name.startswith("max_rotor_") else nd.get(name, 4)
        rows.append(
            (
                name,
                v.unit,
                f"{_f(v.prior_mean, d)} [{_f(v.prior_low, d)}, {_f(v.prior_high, d)}]",
                f"{_f(v.mean, d)} [{_f(v.low, d)}, {_f(v.high, d)}]",
                v.told,
            )
        )
    lines += _columns(rows)
    fits = lv.window_fits()
    if fits:
        lines += ["", "Flown cases: measured / predicted command (posterior mean) per rotor"]
        by: dict[tuple, list] = {}
        for w in fits:
            by.setdefault((w.flight, w.kind, w.t_start), []).append(w)
        for (fi, kind, _t), ws in by.items():
            fl = lv.flights[fi]
            w0 = ws[0]
            tag = "" if w0.used else f"  (not used: {w0.why or 'see the notes'})"
            cmds = ", ".join(f"{w.measured:.3f}/{w.predicted:.3f}" for w in ws)
            lines.append(
                f"  ({fl.beta_deg:g}, {fl.phi_deg:g}) {fl.outcome.value:<7} {kind:<7} "
                f"{w0.t_start:6.2f}-{w0.t_end:6.2f} s roll {w0.phi0_deg:5.2f}: {cmds}{tag}"
            )
    same: dict[str, int] = {}  # one line per kind of outcome-only flight, with its count
    for f in lv.flights:
        if f.windows:
            continue
        why = flight_unused(f)
        text = (
            f"  ({f.beta_deg:g}, {f.phi_deg:g}) {f.outcome.value}"
            + (f" ({f.reason})" if f.reason else "")
            + (
                ": not used (see the notes)"
                if why
                else f": outcome only ({'; '.join(f.notes) or 'no windows'})"
            )
        )
        same[text] = same.get(text, 0) + 1
    lines += [t + (f" x {k} flights" if k > 1 else "") for t, k in same.items()]
    lines += ["", lv.fit().describe()]
    if predictions:
        lines += ["", predictions_table(lv, predictions)]
    lines.append("")
    at = next((p.charge for p in predictions if p.charge is not None), None)
    if at is not None and "sag" in q:
        lines.append(
            f"battery: predicted for a flight at charge {at:.2f} "
            f"({'the lowest flown' if at == lv.charge else 'as asked'}), where every ceiling "
            f"is {1 - q['sag'].mean * (1 - at):.3f} of the full battery's (sag "
            f"{q['sag'].mean:.3f}); the ceilings above are the full battery's"
        )
    lines.append(f"update time {lv.seconds:.2f} s (statics speed; logs read before)")
    for n in lv.notes:
        lines.append(f"note: {n}")
    return "\n".join(lines)


def predictions_table(lv, predictions: Sequence) -> str:
    """Each case's critical rotor's command [95 %], its limit, ``h`` and P(failure), as text."""
    lines = [
        "Predictions (the critical rotor: least margin to its ceiling; its command [95 %]; "
        "P(failure) = P(command > limit)):"
    ]
    labels = lv.platform.rotor_labels()
    rows = [("beta", "phi", "rotor", "command [95 %]", "limit", "h", "P(failure)", "note")]
    for p in predictions:
        if p.p_failure is None:
            rows.append((f"{p.beta_deg:g}", f"{p.phi_deg:g}", "-", "-", "-", "-", "-", p.note))
            continue
        star = "" if p.headroom_measured or not lv.headroom.cases else "*"
        rows.append(
            (
                f"{p.beta_deg:g}",
                f"{p.phi_deg:g}",
                labels[p.rotor - 1],
                f"{p.command:.3f} [{p.command_low:.3f}, {p.command_high:.3f}]",
                f"{p.command_limit:.3f}",
                f"{p.headroom:.3f}{star}",
                f"{p.p_failure:.3f}",
                "; ".join(
                    x
                    for x in (
                        p.note,
                        "beyond the largest measured command + step while the fit does not hold"
                        if p.beyond_measured
                        else "",
                    )
                    if x
                ),
            )
        )
    lines += ["  " + r for r in _columns(rows)]
    lines.append(
        "  (a model's number, not a measurement: statics + the learned posterior + the "
        "simulator's headroom"
        + ("; * not measured at that case)" if any(r[5].endswith("*") for r in rows) else ")")
    )
    return "\n".join(lines)


def _columns(rows: list[tuple]) -> list[str]:
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    out = ["  ".join(v.ljust(w) for v, w in zip(r, widths, strict=True)).rstrip() for r in rows]
    out.insert(1, "  ".join("-" * w for w in widths))
    return out


def _posterior_csv(lv) -> str:
    buf = io.StringIO()
    buf.write(
        f"# posterior draws of pushsafe learn (equal weights); thrust_scale is over "
        f"T_max = {lv.platform.t_max!r} N of {lv.platform.name}\n"
    )
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(PARAMETERS)
    for row in lv.draws.T:
        w.writerow([repr(float(v)) for v in row])
    return buf.getvalue()


def write_learned(lv, out, predictions: Sequence = (), *, base=None, figure: bool = True):
    """Write the files of :data:`FILES` into ``out`` (all or nothing); returns their paths."""
    out = prepare_out_dir(out)
    learned = lv.to_platform()
    q = lv.quantities()
    unc = lv.to_uncertainty(base)
    head = (
        f"Learned by pushsafe learn from {len(lv.flights)} flown case(s) of the belief "
        f"{lv.platform.source}.\n"
        f"Posterior means: max_per_rotor {q['max_per_rotor'].mean:.4g} N "
        f"[{q['max_per_rotor'].low:.4g}, {q['max_per_rotor'].high:.4g}], thrust_curve "
        f"{q['thrust_curve'].mean:.3g} [{q['thrust_curve'].low:.3g}, {q['thrust_curve'].high:.3g}]"
        f", com_offset_y {q['com_offset_y'].mean * 1000:.2f} mm "
        f"[{q['com_offset_y'].low * 1000:.2f}, {q['com_offset_y'].high * 1000:.2f}].\n"
        f"Method: {lv.method}."
    )
    unc_head = (
        "Uncertainty learned by pushsafe learn: use it with --platform learned.toml.\n"
        "thrust_scale is over learned.toml's max_per_rotor and com_offset_y is about its\n"
        "vehicle.com_offset (the posterior's marginals, independent: correlations are not kept);\n"
        "every other quantity is the base uncertainty's "
        f"({'default' if base is None else base.source})."
    )
    files = {}
    with staged_dir(out) as tmp:
        atomic_write(tmp / FILES["platform"], platform_toml(learned, head))
        atomic_write(tmp / FILES["uncertainty"], to_toml(unc, header=unc_head))
        atomic_write(tmp / FILES["posterior"], _posterior_csv(lv))
        doc = lv.to_dict(predictions)
        doc["files"] = {k: v for k, v in FILES.items() if figure or k != "figure"}
        atomic_write(tmp / FILES["json"], json.dumps(json_ready(doc), indent=2, allow_nan=False))
        if figure:
            lv.plot(tmp / FILES["figure"], predictions)
    for k, v in FILES.items():
        if figure or k != "figure":
            files[k] = out / v
    return files


def read_learned(folder) -> dict:
    """What a ``learn --out`` folder holds, parsed: the arguments of
    :class:`~.model.LearnedVehicle` (:meth:`~.model.LearnedVehicle.load` builds it).

    Raises
    ------
    InputFileError
        A missing or damaged file of the folder, naming it.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise InputFileError(
            f"learned {folder}: not a folder (pushsafe learn --out DIR)", param="learned"
        )
    paths = {k: folder / v for k, v in FILES.items()}
    for k in ("platform", "posterior", "json"):
        if not paths[k].is_file():
            raise InputFileError(
                f"learned {folder}: {FILES[k]} is missing (not a pushsafe learn --out folder)",
                param="learned",
            )
    try:
        doc = json.loads(paths["json"].read_text(encoding="utf-8"))
        t_max0 = float(doc["platform"]["max_per_rotor"])
        learned = load_platform(paths["platform"])
        belief = replace(
            learned, t_max=t_max0, name=doc["platform"]["name"], source=doc["platform"]["source"]
        )
        rows = [
            r
            for r in paths["posterior"].read_text(encoding="utf-8").splitlines()
            if r.strip() and not r.startswith("#")
        ]
        cols = rows[0].split(",")
        if cols != list(PARAMETERS[: len(cols)]):
            raise ValueError(f"{FILES['posterior']} has the columns {rows[0]}")
        prior = _prior_from_dict(doc["prior"], belief)
        given = np.array([[float(v) for v in r.split(",")] for r in rows[1:]]).T
        # a folder of an earlier pushsafe has fewer quantities: the rest at their fixed values
        rest = [prior.term(n).p("value") if prior.term(n).fixed else 0.0 for n in PARAMETERS]
        draws = np.array(rest, float)[:, None].repeat(given.shape[1], axis=1)
        draws[: len(cols)] = given
        return {
            "platform": belief,
            "prior": prior,
            "headroom": Headroom.from_dict(doc["headroom"]),
            "model": doc["model"],
            "flights": tuple(_flight_from_dict(f) for f in doc["flights"]),
            "draws": draws,
            "ess": float(doc["ess"]),
            "method": doc["method"],
            "seconds": float(doc["seconds"]),
            "notes": tuple(doc["notes"]),
            "seed": int(doc["seed"]),
            "charge": None if doc.get("charge") is None else float(doc["charge"]),
        }
    except (OSError, ValueError, KeyError, TypeError, IndexError, PushsafeError) as exc:
        raise InputFileError(
            f"learned {folder}: damaged ({type(exc).__name__}: {exc})", param="learned"
        ) from None


def _prior_from_dict(d: dict, platform: Platform | None = None) -> Prior:
    terms = []
    for name in PARAMETERS:
        if name not in d["quantities"]:  # an earlier pushsafe's folder: not learned then
            terms.append(PriorTerm(name, "fixed", (("value", 0.0),), "not learned by that run"))
            continue
        t = dict(d["quantities"][name])
        dist, reason = t.pop("dist"), t.pop("reason", "")
        terms.append(PriorTerm(name, dist, tuple((k, float(v)) for k, v in t.items()), reason))
    return Prior(tuple(terms), d["source"])


def _flight_from_dict(d: dict) -> Flight:
    logs = None
    if d.get("logs"):
        logs = FlightLogs(**{k: None if v is None else Path(v) for k, v in d["logs"].items()})
    windows = None
    if d.get("windows") is not None:
        windows = tuple(
            Window(
                w["kind"],
                w["t_start"],
                w["t_end"],
                w["phi0_deg"],
                w["force_n"],
                tuple(w["u"]),
                int(w["samples"]),
            )
            for w in d["windows"]
        )

    def number(key):
        v = d.get(key)
        return None if v is None else float(v)

    return Flight(
        float(d["beta_deg"]),
        float(d["phi_deg"]),
        Outcome(d["outcome"]),
        d.get("reason", ""),
        logs,
        d.get("label", ""),
        windows,
        tuple(d.get("notes", ())),
        offset=d.get("offset"),
        px4=d.get("px4"),
        aborted_at_phi_deg=number("aborted_at_phi_deg"),
        guard_level=number("guard_level"),
        charge=number("charge"),
        battery=d.get("battery"),
    )
