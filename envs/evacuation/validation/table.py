"""The RiMEA table: every check of tests/test_rimea.py measured for one operational model
(examples/rimea.py records it, docs/crowd.md shows it)."""

from __future__ import annotations

import numpy as np

from antmarch.envs.evacuation.validation.diagram import (
    run_fundamental_diagram,
    run_single_file,
    seyfried_single_file_speed,
    weidmann_speed,
)
from antmarch.envs.evacuation.validation.rimea import (
    rimea9_people,
    run_bottleneck,
    run_corner,
    run_rimea1,
    run_rimea7,
    run_rimea9,
    run_rimea10,
    run_rimea11,
    run_rimea12,
)

__all__ = ["RIMEA_MODELS", "rimea_cells", "rimea_checks"]


# -- the RiMEA table (examples/rimea.py measures it, docs/crowd.md shows it) ---------------------
RIMEA_MODELS = ("social_force", "speed")


def _within(v: float, lo: float, hi: float) -> bool:
    return bool(lo <= v <= hi)


def rimea_checks(model: str, fd_rows: list[dict] | None = None) -> list[dict]:
    """Every check of tests/test_rimea.py for one operational ``model``, measured: rows of
    ``test``, ``criterion``, ``measured`` (text) and ``passed`` (bool). ``fd_rows``: the
    fundamental diagram at 0.5-4 P/m² (:func:`run_fundamental_diagram`), measured if None."""
    dyn = {"model": model}
    rows = []

    def row(test: str, criterion: str, measured: str, passed: bool) -> None:
        rows.append({"test": test, "criterion": criterion, "measured": measured, "passed": bool(passed)})

    t40, t20 = run_rimea1(40.0, **dyn), run_rimea1(20.0, **dyn)
    row("RiMEA 1: 40 m of corridor", "26-34 s", f"{t40:.2f} s (20 m: {t20:.2f} s)", _within(t40, 26, 34))
    fd = fd_rows if fd_rows is not None else run_fundamental_diagram(model=model)
    dens = np.array([r["density"] for r in fd])
    v = np.array([r["velocity"] for r in fd])
    gap = np.abs(v - weidmann_speed(dens))
    if model == "speed":
        worst = float(gap.max())
        row(
            "RiMEA 4: speed against density",
            "within 0.10 m/s of Weidmann at 0.5-4 P/m², never rising",
            f"worst {worst:.3f} m/s",
            worst <= 0.10 and bool(np.all(np.diff(v) <= 1e-9)),
        )
    else:
        low = dens <= 2.05
        worst = float(gap[low].max())
        row(
            "RiMEA 4: speed against density",
            "within 0.35 m/s of Weidmann at 0.5-2 P/m², falling",
            f"worst {worst:.3f} m/s (0.5-2 P/m²); {v[-1]:.3f} m/s at {dens[-1]:.1f} P/m²",
            worst <= 0.35 and bool(np.all(np.diff(v[low]) < 0)),
        )
    for which, test in (
        ("rimea6", "RiMEA 6: 20 people round a corner"),
        ("rimea15", "RiMEA 15: 500 round a corner"),
    ):
        r = run_corner(which, max_cycles=600 if which == "rimea6" else 4000, **dyn)
        row(
            test,
            "all out; no body nearer the wall than its radius",
            f"{r['evacuated']}/{r['people']} out; closest {r['closest']:.3f} m (radius {r['radius']} m)",
            r["evacuated"] == r["people"] and r["closest"] >= r["radius"] - 1e-9,
        )
    r7 = run_rimea7(50, **dyn)
    err = float(np.abs(r7["walked"] - r7["assigned"]).max())
    row(
        "RiMEA 7: speeds by age group",
        "each walks its own speed within 0.02 m/s",
        f"worst {err:.4f} m/s",
        err <= 0.02,
    )
    for length, what in ((4.0, "1 m x 4 m corridor"), (0.5, "1 m x 0.5 m door")):
        r = run_bottleneck(1.0, length, **dyn)
        row(
            f"bottleneck, {what}, 150 people",
            "specific flow 1.3-1.9 P/(m s) (Seyfried 2009: 1.6-1.9)",
            f"{r['specific_flow']:.2f} P/(m s)",
            _within(r["specific_flow"], 1.3, 1.9) and r["crossed"] == 150,
        )
    people = rimea9_people(1000, seed=0)
    a, b = run_rimea9(people, **dyn), run_rimea9(people, closed=("L1", "L2"), **dyn)
    ratio = b["time"] / a["time"]
    row(
        "RiMEA 9: 1000 people, 4 doors, then 2 closed",
        "t_B / t_A about 2 (1.7-2.3)",
        f"{a['time']:.1f} s / {b['time']:.1f} s: {ratio:.2f}",
        _within(ratio, 1.7, 2.3) and a["evacuated"] == b["evacuated"] == 1000,
    )
    r10 = run_rimea10(**dyn)
    wrong = sum(x != y for x, y in zip(r10["assigned"], r10["left"]))
    row(
        "RiMEA 10: 23 people, assigned exits",
        "everyone leaves by its assigned exit",
        f"{r10['evacuated']}/23 out, {wrong} by another exit",
        r10["evacuated"] == 23 and wrong == 0,
    )
    c, nr = run_rimea11(**dyn), run_rimea11(choice=False, **dyn)
    d1, d2 = c["doors"]["exit 1"], c["doors"]["exit 2"]
    row(
        "RiMEA 11: 1000 people, exit choice (ours)",
        "exit 1 preferred, exit 2 used (>= 100)",
        f"exit 1 {d1}, exit 2 {d2}, out in {c['time']:.1f} s (all to the nearest: {nr['doors']['exit 1']}, "
        f"{nr['doors']['exit 2']}, {nr['evacuated']}/1000 out in {nr['time']:.1f} s)",
        c["evacuated"] == 1000 and d1 > d2 >= 100,
    )
    r12 = run_rimea12(**dyn)
    share, top = float((r12["first"] > 2.0).mean()), float(r12["second"].max())
    row(
        "RiMEA 12: a corridor between two rooms, 150 people",
        "queue before the corridor (> 2 P/m² most of the run), never 2 P/m² before the exit",
        f"corridor above 2 P/m² {100 * share:.0f} % of the run; exit at most {top:.2f} P/m² "
        f"(above 2 for {100 * float((r12['second'] > 2.0).mean()):.0f} %); flows "
        f"{r12['corridor_flow']:.2f} P/s out of the corridor, {r12['exit_flow']:.2f} P/s out of the exit",
        r12["evacuated"] == 150 and share > 0.5 and top < 2.0,
    )
    sf = [run_single_file(rho, **dyn) for rho in (1.0, 1.5, 1.8)]
    ref = [float(seyfried_single_file_speed(r["density"])) for r in sf]
    row(
        "RiMEA 16: single-file ring (1D)",
        "within 0.15 m/s of Seyfried (2005) at 1.0, 1.5, 1.8 P/m",
        ", ".join(f"{r['velocity']:.3f}" for r in sf) + " m/s against " + ", ".join(f"{x:.3f}" for x in ref),
        all(abs(r["velocity"] - x) <= 0.15 for r, x in zip(sf, ref)),
    )
    return rows


def rimea_cells(data: dict) -> tuple[list[str], list[list[str]]]:
    """The RiMEA table of ``data`` (``{"models": [...], "rows": {model: rimea_checks(model)}}``):
    its columns, and one row per check with the measured figure and yes / NO for each model."""
    models = data["models"]
    rows = []
    for k, r in enumerate(data["rows"][models[0]]):
        cells = [
            f"{data['rows'][m][k]['measured']}: {'yes' if data['rows'][m][k]['passed'] else 'NO'}"
            for m in models
        ]
        criteria = [data["rows"][m][k]["criterion"] for m in models]
        # a criterion that differs between the models (RiMEA 4: what each claims) names each
        criterion = (
            criteria[0]
            if len(set(criteria)) == 1
            else "; ".join(f"{m}: {c}" for m, c in zip(models, criteria))
        )
        rows.append([r["test"], criterion, *cells])
    return ["check", "criterion", *models], rows
