"""The RiMEA suite on evacuation_v0: the table (guideline vs antmarch) and the fundamental diagram.

    python examples/rimea.py [--out examples/figures/fundamental_diagram.png] [--record]

Runs every check of tests/test_rimea.py (RiMEA 1, 4, 6, 7, 9, 10, 11, 12, 15, 16 and Seyfried's
bottleneck) for each operational model (``dynamics={"model": ...}``) and prints one table: the
criterion, what each model measured, and whether it is within. ``--record`` also saves it, and
the fundamental diagram's table, in docs/results/ (``rimea``, ``fundamental-diagram``) and fills
docs/crowd.md's blocks from them. It plots both models'
speed and specific flow against density beside Weidmann's curve and the SFPE handbook's: a 40 m x 4 m
corridor, periodic in x (``reset(options={"periodic": ...})``), is filled on a triangular
lattice at each density (0.5 to 4 P/m²), which it then holds, and read in a 10 m measurement
area in its middle from 10 s to 30 s. It also prints the worst overlap of two bodies seen.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from antmarch.agents.output.tables import add_record_option, command_of, publish, table_from
from antmarch.envs.evacuation import validation as crowd

FIGURE = Path(__file__).resolve().parent / "figures" / "fundamental_diagram.png"
ROOT = Path(__file__).resolve().parents[1]
DENSITIES = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0)
MODELS = {"social_force": "social force model", "speed": "speed model (collision-free)"}
COLOURS = {"social_force": "tab:red", "speed": "tab:blue"}


def worst_gap(rows: list[dict]) -> float:
    """The largest |speed - Weidmann| (m/s) over the rows."""
    return max(abs(r["velocity"] - float(crowd.weidmann_speed(r["density"]))) for r in rows)


def plot(curves: dict[str, list[dict]], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    grid = np.linspace(0.3, 5.4, 200)
    vw = crowd.weidmann_speed(grid)
    vs = crowd.sfpe_speed(grid)
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 5.6))
    for ax, flow in ((ax1, False), (ax2, True)):
        ax.plot(grid, grid * vw if flow else vw, color="0.3", lw=2, label="Weidmann (1993)")
        ax.plot(grid, grid * vs if flow else vs, color="0.55", lw=1.5, ls="--", label="SFPE handbook")
        top = 0.0
        for model, rows in curves.items():
            rho = np.array([r["density"] for r in rows])
            v = np.array([r["velocity"] for r in rows])
            y = rho * v if flow else v
            top = max(top, float(np.nanmax(y)))
            label = f"antmarch, {MODELS[model]}: worst |v - Weidmann| {worst_gap(rows):.2f} m/s"
            ax.plot(rho, y, "o-", color=COLOURS[model], ms=6, label=label)
        ax.set_xlabel("density (persons / m²)")
        ax.set_xlim(0, 5.5)
        ax.grid(alpha=0.3)
    ax1.fill_between(grid, vw - 0.1, vw + 0.1, color="0.3", alpha=0.1, label="Weidmann ± 0.10 m/s")
    ax2.axhspan(1.6, 1.9, color="tab:green", alpha=0.12, label="1 m bottleneck, Seyfried (2009)")
    ax1.set_ylabel("mean velocity along the walking direction (m/s)")
    ax2.set_ylabel("specific flow (persons / (m s))")
    ax1.set_title("Speed against density")
    ax2.set_title("Specific flow against density")
    ax1.set_ylim(0, 1.5)
    ax2.set_ylim(0, max(2.2, top + 0.3))
    handles, labels = [], []
    for ax in (ax1, ax2):
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    fig.legend(handles, labels, loc="lower center", ncol=2, fontsize=8.5, frameon=False)
    fig.suptitle(
        "Fundamental diagram at held densities: a 40 m x 4 m corridor, periodic in x, everyone walking east; "
        "read in a 10 m area, 10-30 s",
        fontsize=10,
    )
    fig.tight_layout(rect=(0, 0.17, 1, 1))
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.stem + ".tmp" + out.suffix)
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(out)


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, default=FIGURE, help="where the fundamental diagram PNG goes")
    add_record_option(p)
    args = p.parse_args(argv)
    models = list(crowd.RIMEA_MODELS)
    curves = {m: crowd.run_fundamental_diagram(densities=DENSITIES, model=m) for m in models}
    rows = {}
    for m in models:
        rows[m] = crowd.rimea_checks(m, curves[m])
        print(f"{m}: {sum(r['passed'] for r in rows[m])} of {len(rows[m])} checks within", flush=True)
    data = {"models": models, "rows": rows}
    command = command_of(__file__, argv)
    print()
    columns, cells = crowd.rimea_cells(data)
    caption = "RiMEA on evacuation_v0, both operational models: each check's criterion, the measured figure, within or NO"
    publish(table_from("rimea", command, columns, cells, caption), ROOT, args.record)
    fd = []
    for model in models:
        for r in curves[model]:
            w = float(crowd.weidmann_speed(r["density"]))
            sf = float(crowd.sfpe_speed(r["density"]))
            fd.append(
                [
                    model,
                    f"{r['set']:.1f}",
                    f"{r['density']:.2f}",
                    f"{r['velocity']:.3f}",
                    f"{w:.3f}",
                    f"{sf:.3f}",
                ]
                + [f"{r['specific_flow']:.2f}", f"{100 * r['overlap']:.1f}"]
            )
    columns = ["model", "set density (P/m²)", "measured density", "velocity (m/s)", "Weidmann (m/s)"]
    columns += ["SFPE (m/s)", "specific flow (P/(m s))", "worst overlap (cm)"]
    gaps = "; ".join(f"{m}: worst |velocity - Weidmann| {worst_gap(curves[m]):.3f} m/s" for m in models)
    caption = "a 40 m x 4 m corridor, periodic in x, held at each density, everyone walking east; read in a 10 m area, 10-30 s"
    publish(table_from("fundamental-diagram", command, columns, fd, caption, gaps + "."), ROOT, args.record)
    plot(curves, args.out)
    print(f"\nwrote {args.out}")
    return {"tables": rows, "fundamental_diagram": curves}


if __name__ == "__main__":
    main()
