"""The search of :func:`~pushsafe.optimize.optimize`: differential evolution, a local polish,
the dense-grid cross-check and the plateau (see :mod:`pushsafe.optimize`, *Method*).
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Callable, Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from .._util import read_toml
from .._version import __version__
from ..design import check_beta
from ..errors import PlatformError, PushsafeError
from ..platform import PRESETS, Platform, load_platform, platform_from_dict
from ..zones import (
    ZoneSettings,
    zone_settings,
)
from .keys import _MISSING, Vary, _check_vary, _get, parse_vary
from .objective import _Candidates
from .result import GridCheck, OptimizeResult, Plateau, SurfaceForce, _objective_text

__all__ = ["LIMITS", "OBJECTIVES", "optimize"]

OBJECTIVES = ("worst", "mean")
LIMITS = ("safe", "critical")
#: Points per key of the cross-check grid, by how the candidates are evaluated (together
#: with a linear allocation, together per min-max layout, one by one) and how many keys vary.
#: A min-max candidate's check (can it hover: a linear programme) costs a few ms.
_GRID_POINTS = {
    "linear": {1: 401, 2: 41, 3: 13, 4: 7},
    "min-max": {1: 201, 2: 25, 3: 9, 4: 5},
    None: {1: 101, 2: 15, 3: 7, 4: 5},
}
#: Values within this relative distance of the optimum are equally good (1 uN per N).
_PLATEAU_RTOL = 1e-6


# -- the search ----------------------------------------------------------------
def _platform_data(platform: str | Path | Mapping) -> tuple[Platform, dict, str, str | None]:
    """The baseline platform, its parsed file, its source and the file's text (for TOML)."""
    if isinstance(platform, Mapping):
        data = copy.deepcopy(dict(platform))
        return platform_from_dict(data, "<dict>"), data, "<dict>", None
    base = load_platform(platform)  # the same errors as every command
    data, source = read_toml(platform, {p: f"{p}.toml" for p in PRESETS}, "platform", PlatformError)
    if str(platform) in PRESETS:
        text = resources.files("pushsafe.presets").joinpath(f"{platform}.toml").read_text()
    else:
        text = Path(platform).read_text(encoding="utf-8-sig")
    return base, data, source, text


def _derived_thrust_key(data: dict, vary: Sequence[Vary]) -> tuple[dict, str | None]:
    """Leave out the derived one of ``thrust.max_per_rotor`` / ``thrust.hover_ratio``."""
    thr = data.get("thrust")
    if not (isinstance(thr, dict) and "max_per_rotor" in thr and "hover_ratio" in thr):
        return data, None
    varied = {v.key for v in vary}
    if "thrust.max_per_rotor" in varied and "thrust.hover_ratio" in varied:
        return data, None
    drop = "max_per_rotor" if "thrust.hover_ratio" in varied else "hover_ratio"
    out = dict(data)
    out["thrust"] = {k: v for k, v in thr.items() if k != drop}
    keep = "hover_ratio" if drop == "max_per_rotor" else "max_per_rotor"
    return out, (
        f"thrust.{drop} is left out of the candidates (the file gives both; they must agree "
        f"within 1 %, and thrust.{keep} is the one kept)"
    )


def _global(cands: _Candidates, d: int, x0: np.ndarray | None, seed: int) -> np.ndarray:
    """The global stage in the unit cube (its evaluations land in ``cands.seen``); returns
    how far the last population still spreads per key (the polish's bracket)."""
    from scipy.optimize import differential_evolution

    res = differential_evolution(
        lambda u: cands.loss(np.asarray(u).T),
        bounds=[(0.0, 1.0)] * d,
        popsize=12 if d == 1 else 10,
        maxiter=50 if d == 1 else 80,
        tol=1e-8,
        seed=seed,
        polish=False,
        vectorized=True,
        updating="deferred",
        x0=x0,
    )
    return np.ptp(res.population, axis=0)  # how far the population still spreads, per key


def _polish(
    cands: _Candidates, u0: np.ndarray, spread: np.ndarray, maxfev: int = 150
) -> tuple[np.ndarray, float] | None:
    """Local polish from ``u0`` (unit cube); the best point it evaluated (key values, N)."""
    from scipy.optimize import minimize, minimize_scalar

    best: list = [None, -math.inf]

    def loss(u: np.ndarray) -> float:
        val = float(cands.loss(u)[0])
        if val < 1.0 and -val > best[1]:  # +1 marks a skipped candidate
            best[0], best[1] = cands.x_of(u)[0], -val
        return val

    d = u0.size
    w = np.clip(2 * spread, 1e-6, 0.25)
    if d == 1:
        lo, hi = max(0.0, u0[0] - w[0]), min(1.0, u0[0] + w[0])
        loss(np.array([[u0[0]]]))
        minimize_scalar(
            lambda t: loss(np.array([[t]])),
            bounds=(lo, hi),
            method="bounded",
            options={"xatol": 1e-10, "maxiter": 200},
        )
    else:
        step = np.where(u0 + w <= 1.0, w, -w)
        simplex = np.vstack([u0] + [u0 + np.eye(d)[i] * step[i] for i in range(d)])
        minimize(
            lambda u: loss(np.asarray(u)[None, :]),
            u0,
            method="Nelder-Mead",
            bounds=[(0.0, 1.0)] * d,
            options={
                "xatol": 1e-9,
                "fatol": 1e-12,
                "maxfev": maxfev * d,
                "initial_simplex": simplex,
            },
        )
    if best[0] is not None:  # an optimum on a bound: neither polish evaluates the bound itself
        u_best = cands.u_of(best[0])
        near = np.minimum(u_best, 1 - u_best) < 1e-3
        for i in np.flatnonzero(near):
            for snap in (np.where(np.arange(d) == i, np.round(u_best), u_best),
                         np.where(near, np.round(u_best), u_best)):  # fmt: skip
                loss(snap[None, :])
    return None if best[0] is None else (np.asarray(best[0], float), float(best[1]))


def _grid(cands: _Candidates, vary: Sequence[Vary], points: int):
    axes = tuple(np.linspace(v.low, v.high, points) for v in vary)
    mesh = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
    vals, per = cands.evaluate(mesh.reshape(-1, len(vary)))
    shape = mesh.shape[:-1]
    return axes, vals.reshape(shape), per.reshape(shape + (per.shape[-1],))


def _plateau(
    cands: _Candidates, vary: Sequence[Vary], axes, values: np.ndarray, x_best, v_best: float
) -> tuple[Plateau | None, np.ndarray | None]:
    """Where the optimum is flat or not unique, and the point in its middle.

    Flat grid points next to the optimum (one key: their run's ends bisected), and for two
    or more keys the optima of local searches from the grid's best points spread apart:
    a ridge of equal optima (a curve of ``(b1, b2)``, say) has no grid point on it.
    """
    from scipy import ndimage

    d = len(vary)
    tol = _PLATEAU_RTOL * max(abs(v_best), 1e-12)
    span = np.array([v.high - v.low for v in vary])
    step = span / (np.array([ax.size for ax in axes]) - 1)
    with np.errstate(invalid="ignore"):
        flat = values >= v_best - tol
    near = tuple(int(np.argmin(np.abs(ax - x))) for ax, x in zip(axes, x_best, strict=True))
    optimal = [np.asarray(x_best, float)]
    if flat[near]:
        labels, _ = ndimage.label(flat)
        idx = np.argwhere(labels == labels[near])
        optimal += [np.array([axes[j][i[j]] for j in range(d)]) for i in idx]
    if d >= 2:
        for u0 in _spread_starts(values, axes, cands, n=4):
            got = _polish(cands, u0, np.full(d, 2.0 / max(ax.size for ax in axes)), maxfev=30)
            if got is not None and got[1] >= v_best - tol:
                optimal.append(got[0])
    pts = np.array(optimal)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    if not np.any(hi - lo > 1.5 * step):
        return None, None
    extent = {v.key: (float(lo[j]), float(hi[j])) for j, v in enumerate(vary)}
    if d == 1 and flat[near]:
        run = np.flatnonzero(ndimage.label(flat)[0] == ndimage.label(flat)[0][near])
        extent = {vary[0].key: _refine_1d(cands, axes[0], run, v_best, tol)}
        lo = np.array([extent[vary[0].key][0]])
        hi = np.array([extent[vary[0].key][1]])
        mid = 0.5 * (lo + hi)
        if not cands.evaluate(mid[None, :])[0][0] >= v_best - tol:
            mid = pts[np.argmin(np.abs(pts[:, 0] - mid[0]))]
    else:
        centre = 0.5 * (lo + hi)
        mid = pts[np.argmin(np.sum(((pts - centre) / span) ** 2, axis=1))]
    if cands.objective == "worst" and cands.betas.size > 1:
        mid = _leximin(cands, pts, mid, tol)
    samples = tuple(dict.fromkeys(tuple(float(v) for v in p) for p in pts))
    return Plateau(extent, samples), mid


def _leximin(cands: _Candidates, pts: np.ndarray, mid: np.ndarray, tol: float) -> np.ndarray:
    """The plateau point whose next-worst surface, then the next, is the best (leximin).

    Every point of the plateau holds the same worst surface (within ``tol``); among them
    the ties break by the sorted per-surface forces, from the second-worst up; an exact
    tie keeps ``mid`` (the plateau's middle)."""
    cand = np.vstack([mid[None, :], pts])
    _, per = cands.evaluate(cand)
    ok = np.all(np.isfinite(per), axis=1)
    if not np.any(ok):
        return mid
    srt = np.sort(per, axis=1)
    best = 0 if ok[0] else int(np.flatnonzero(ok)[0])
    for i in np.flatnonzero(ok):
        for a, b in zip(srt[i, 1:], srt[best, 1:], strict=True):
            if a > b + tol:
                best = i
                break
            if a < b - tol:
                break
    return cand[best]


def _spread_starts(values: np.ndarray, axes, cands: _Candidates, n: int) -> list[np.ndarray]:
    """The ``n`` best grid points at least three grid steps apart (unit-cube coordinates)."""
    order = np.argsort(np.where(np.isnan(values), -np.inf, values), axis=None)[::-1]
    picked: list[np.ndarray] = []
    for flat_i in order:
        if not np.isfinite(values.flat[flat_i]) or len(picked) >= n:
            break
        i = np.array(np.unravel_index(flat_i, values.shape))
        if all(np.max(np.abs(i - j)) >= 3 for j in picked):
            picked.append(i)
    return [cands.u_of([axes[k][i[k]] for k in range(len(axes))]) for i in picked]


def _refine_1d(cands: _Candidates, axis: np.ndarray, idx: np.ndarray, v_best: float, tol: float):
    """The ends of a flat run of grid points, bisected to 1e-9 of the key's range."""

    def flat(x):
        v = cands.evaluate(np.array([[x]]))[0][0]
        return bool(v >= v_best - tol)

    ends = []
    for inner, outer in ((idx.min(), idx.min() - 1), (idx.max(), idx.max() + 1)):
        if outer < 0 or outer >= axis.size:
            ends.append(float(axis[inner]))
            continue
        a, b = float(axis[inner]), float(axis[outer])
        while abs(b - a) > 1e-9 * (axis[-1] - axis[0]):
            m = 0.5 * (a + b)
            a, b = (m, b) if flat(m) else (a, m)
        ends.append(a)
    return (ends[0], ends[1])


def _toml_text(
    text: str | None, data: dict, result_bits: dict[str, Any], notes_drop: str | None
) -> str:
    """``optimized.toml``: the file (comments kept) with the optimum applied, provenance on top."""
    import tomlkit

    best, vary = result_bits["best"], result_bits["vary"]
    doc = tomlkit.parse(text) if text is not None else tomlkit.document()
    if text is None:
        for k, v in data.items():
            doc[k] = v
    for v in vary:
        *parents, last = v.path
        node: Any = doc
        for part in parents:
            if not isinstance(part, int) and part not in node:
                node[part] = tomlkit.table()
            node = node[part]
        old = node.get(last) if isinstance(last, str) else node[last]
        item = tomlkit.item(float(best[v.key]))
        if isinstance(last, str):
            was = "default" if old is None else f"{float(old):g}"
            unit = old.trivia.comment.lstrip("# ") if hasattr(old, "trivia") else ""
            item.comment(f"{unit + '; ' if unit else ''}optimised by pushsafe optimize (was {was})")
        node[last] = item
    if notes_drop:
        thr = doc["thrust"]
        for k in ("hover_ratio", "max_per_rotor"):
            if k in thr and k not in data.get("thrust", {}):
                del thr[k]
    name = str(doc.get("name", data.get("name", "platform")))
    doc["name"] = f"{name} (optimised)"
    head = [
        f"# Optimised by pushsafe {__version__} optimize from {result_bits['source']}:",
        "#   varied " + ", ".join(f"{v.key} in [{v.low:g}, {v.high:g}]" for v in vary),
        "#   best   " + ", ".join(f"{v.key} = {best[v.key]!r}" for v in vary),
        f"#   objective: {result_bits['objective_text']}",
        f"#   ({result_bits['settings']}): {result_bits['value_n']:.4f} N, "
        f"the file's platform {result_bits['baseline_value_n']:.4f} N",
        f"#   method: {result_bits['method']}",
        "#   Statics only: rehearse it with `pushsafe campaign --platform THIS_FILE` first.",
    ]
    if notes_drop:
        head.append(f"#   {notes_drop}")
    return "\n".join(head) + "\n" + tomlkit.dumps(doc)


def optimize(
    platform: str | Path | Mapping = "x500-paper",
    betas_deg: Sequence[float] = (30.0, 60.0, 90.0),
    vary: Sequence[str | Vary] = ("manipulator.b1=0.02:0.4",),
    *,
    objective: str = "worst",
    limit: str = "safe",
    settings: ZoneSettings | None = None,
    grid_points: int | None = None,
    seed: int = 0,
    progress: Callable[[str], None] | None = None,
) -> OptimizeResult:
    """The values of the varied keys that give the largest safe push (see the module docstring).

    Parameters
    ----------
    platform
        A preset name, a platform TOML path, or the parsed file as a dict.
    betas_deg
        The surfaces to serve, ``beta0`` in deg (``0 < |beta| <= 90``).
    vary
        ``"SECTION.KEY=LOW:HIGH"`` strings or :class:`Vary` objects (1 to :data:`MAX_KEYS`).
    objective
        ``"worst"`` (the smallest over the surfaces) or ``"mean"``.
    limit
        ``"safe"`` (``max_force_safe_n``) or ``"critical"`` (``max_force_critical_n``).
    settings
        Zone settings (``eta``, ``model``, ``rotors``); default
        :class:`~pushsafe.zones.ZoneSettings`.
    grid_points
        Points per key of the cross-check grid (default 401 for one key, 41 for two; 101
        and 15 where the candidates are evaluated one by one).
    seed
        Seed of the global stage (the result is the same for the same seed).
    progress
        Called with the name of each stage.

    Raises
    ------
    PushsafeError
        One line naming the input: a bad ``vary`` (unknown or non-numeric key, ``LOW >=
        HIGH``, a bound outside the key's range), a bad surface, objective, limit or grid,
        or no valid candidate at all.
    """
    settings = zone_settings(settings)
    if objective not in OBJECTIVES:
        raise PushsafeError(
            f"objective = {objective!r} is unknown; allowed: {', '.join(OBJECTIVES)}",
            param="objective",
        )
    if limit not in LIMITS:
        raise PushsafeError(
            f"limit = {limit!r} is unknown; allowed: {', '.join(LIMITS)}", param="limit"
        )
    betas = [check_beta(float(b)) for b in betas_deg]
    if not betas:
        raise PushsafeError("beta: give at least one surface", param="beta")
    twice = sorted({b for b in betas if betas.count(b) > 1})
    if twice:
        raise PushsafeError(
            f"beta: {', '.join(f'{b:g}' for b in twice)} deg given twice; each surface once "
            "(a repeat would weigh it twice in the mean and nothing in the worst)",
            param="beta",
        )
    vs = tuple(v if isinstance(v, Vary) else parse_vary(v) for v in vary)
    if grid_points is not None and (
        isinstance(grid_points, bool) or not isinstance(grid_points, int) or grid_points < 3
    ):
        raise PushsafeError(
            f"grid_points = {grid_points!r}: must be an integer >= 3", param="grid_points"
        )
    say = progress or (lambda _s: None)
    base, data, source, text = _platform_data(platform)
    cand_data, drop_note = _derived_thrust_key(data, vs)
    _check_vary(cand_data, source, vs)
    cands = _Candidates(cand_data, source, vs, betas, settings, objective, limit)
    d = len(vs)
    baseline = {v.key: _get(data, v.path) for v in vs}
    baseline = {k: (None if x is _MISSING else float(x)) for k, x in baseline.items()}

    say("optimiser")
    t0 = time.perf_counter()
    x0 = None
    if all(baseline[v.key] is not None and v.low <= baseline[v.key] <= v.high for v in vs):
        x0 = cands.u_of([baseline[v.key] for v in vs])
    spread = _global(cands, d, x0, seed)
    found = cands.best_seen()
    if found is not None:
        _polish(cands, cands.u_of(found[0]), spread)
    optimizer_s = time.perf_counter() - t0
    n_opt = len(cands.seen)
    found = cands.best_seen()

    say("grid")
    t0 = time.perf_counter()
    points = grid_points or _GRID_POINTS[cands.batch_kind()][d]
    axes, gvals, gforces = _grid(cands, vs, points)
    grid_s = time.perf_counter() - t0
    if found is None and not np.isfinite(gvals).any():
        reasons = cands.skipped()
        raise PushsafeError(
            f"vary {' '.join(v.text() for v in vs)}: no candidate is a valid platform "
            f"({reasons[0][0] if reasons else 'no reason recorded'})",
            param="vary",
        )
    notes = [drop_note] if drop_note else []
    method = (
        f"scipy.optimize.differential_evolution (seed {seed}, vectorised, {n_opt} candidates) + "
        + (
            "scipy.optimize.minimize_scalar (bounded) polish"
            if d == 1
            else "scipy.optimize.minimize (Nelder-Mead, bounded) polish"
        )
    )
    gi = int(np.nanargmax(gvals)) if np.isfinite(gvals).any() else None
    g_best_x = None
    if gi is not None:
        at = np.unravel_index(gi, gvals.shape)
        g_best_x = np.array([ax[i] for ax, i in zip(axes, at, strict=True)])
    g_best_v = float(gvals.flat[gi]) if gi is not None else math.nan
    if found is None or (gi is not None and g_best_v > found[1] + 1e-9 * abs(found[1])):
        # The global stage missed what the grid found: polish from the grid's best too.
        _polish(cands, cands.u_of(g_best_x), np.full(d, 1.0 / (points - 1)))
        found = cands.best_seen()
        method += "; polished again from the grid's best point, which the global stage missed"
        notes.append("the grid found a better point than the global stage; polished from it")
    x_best, v_best = np.array(found[0]), found[1]

    plateau, mid = _plateau(cands, vs, axes, gvals, x_best, v_best)
    if plateau is not None and mid is not None:
        x_best = mid
        v_best = float(cands.evaluate(mid[None, :])[0][0])

    for v, x in zip(vs, x_best, strict=True):  # an optimum at a bound says so
        if min(abs(x - v.low), abs(v.high - x)) <= 1e-6 * max(v.high - v.low, 1e-12):
            end = "upper" if abs(v.high - x) < abs(x - v.low) else "lower"
            notes.append(
                f"{v.key} = {x:.6g} is at the {end} bound of its range: the optimum may lie "
                "beyond it (widen the range, if the vehicle allows)"
            )
    # the reported numbers: force_limits, the same as `design` prints
    best_p = cands.platform(x_best)
    f_best = cands.exact_forces(best_p)
    f_base = cands.exact_forces(base)
    value = float(cands.aggregate(f_best))
    base_value = float(cands.aggregate(f_base))
    best = {v.key: float(x) for v, x in zip(vs, x_best, strict=True)}
    grid = GridCheck(
        axes=axes,
        values=gvals,
        forces=gforces,
        best={}
        if g_best_x is None
        else {v.key: float(x) for v, x in zip(vs, g_best_x, strict=True)},
        best_value_n=g_best_v,
        gap=value - g_best_v,
    )
    per_surface = tuple(
        SurfaceForce(b, float(fb), float(fa))
        for b, fb, fa in zip(betas, f_base, f_best, strict=True)
    )
    bits = {
        "best": best,
        "vary": vs,
        "source": source,
        "objective_text": _objective_text(objective, limit, betas),
        "settings": settings.describe(),
        "value_n": value,
        "baseline_value_n": base_value,
        "method": method,
    }
    return OptimizeResult(
        platform=base.name,
        source=source,
        settings=settings,
        objective=objective,
        limit=limit,
        betas_deg=tuple(betas),
        vary=vs,
        best=best,
        value_n=value,
        baseline=baseline,
        baseline_value_n=base_value,
        per_surface=per_surface,
        grid=grid,
        plateau=plateau,
        evaluated=len(cands.seen),
        skipped=tuple(cands.skipped()),
        method=method,
        notes=tuple(notes),
        toml_text=_toml_text(text, cand_data, bits, drop_note),
        optimizer_s=optimizer_s,
        grid_s=grid_s,
    )
