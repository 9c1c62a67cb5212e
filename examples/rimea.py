"""The RiMEA suite on evacuation_v0: the table (guideline vs antmarch) and the fundamental diagram.

    python examples/rimea.py [--out examples/figures/fundamental_diagram.png] [--no-rimea9]

Runs the checks of tests/test_rimea.py (RiMEA 1, 9, and Seyfried's bottleneck), prints their
table, and plots speed and specific flow against density beside Weidmann's curve: a 40 m x 4 m
corridor, periodic in x (``reset(options={"periodic": ...})``), is filled on a triangular
lattice at each density (0.5 to 4 P/m²), which it then holds, and read in a 10 m measurement
area in its middle from 10 s to 30 s. It also prints the worst overlap of two bodies seen.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from antmarch.agents.benchmark import crowd

FIGURE = Path(__file__).resolve().parent / "figures" / "fundamental_diagram.png"
DENSITIES = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0)
# Densities (P/m²) up to which the speed follows Weidmann's curve within 0.1 m/s.
AGREES_UP_TO = 2.0


def table(rimea9: bool = True) -> list[tuple[str, str, str, bool]]:
    rows = []
    t = crowd.run_rimea1(40.0)
    rows.append(("RiMEA 1: 40 m corridor, 1.33 m/s", "26-34 s", f"{t:.2f} s", 26 <= t <= 34))
    for length, what in ((4.0, "1 m x 4 m corridor"), (0.5, "1 m x 0.5 m door")):
        r = crowd.run_bottleneck(1.0, length)
        js = r["specific_flow"]
        rows.append(
            (
                f"bottleneck, {what}, 150 people: specific flow",
                "1.6-1.9 P/(m s) (Seyfried 2009); design 1.3-1.6",
                f"{js:.2f} P/(m s)",
                1.3 <= js <= 1.9,
            )
        )
    if rimea9:
        people = crowd.rimea9_people(1000, seed=0)
        a = crowd.run_rimea9(people)
        b = crowd.run_rimea9(people, closed=("L1", "L2"))
        ratio = b["time"] / a["time"]
        rows.append(
            (
                "RiMEA 9: 1000 people, 4 doors, then 2 closed: t_B / t_A",
                "about 2",
                f"{a['time']:.1f} s / {b['time']:.1f} s: {ratio:.2f}",
                1.7 <= ratio <= 2.3,
            )
        )
    return rows


def plot(rows: list[dict], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rho = np.array([r["density"] for r in rows])
    v = np.array([r["speed"] for r in rows])
    grid = np.linspace(0.3, 5.4, 200)
    vw = crowd.weidmann_speed(grid)
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.4))
    for ax, ours, ref, label in (
        (ax1, v, vw, "mean speed (m/s)"),
        (ax2, rho * v, grid * vw, "specific flow (persons / (m s))"),
    ):
        ax.plot(grid, ref, color="0.3", lw=2, label="Weidmann (1993)")
        ax.plot(rho, ours, "o-", color="tab:red", ms=7, label="antmarch evacuation_v0, periodic corridor")
        ax.axvspan(AGREES_UP_TO + 0.25, 5.5, color="0.5", alpha=0.08)
        ax.set_xlabel("density (persons / m²)")
        ax.set_ylabel(label)
        ax.set_xlim(0, 5.5)
        ax.grid(alpha=0.3)
    ax2.axhspan(1.6, 1.9, color="tab:blue", alpha=0.12, label="1 m bottleneck, Seyfried (2009)")
    ax1.set_title("Speed against density")
    ax2.set_title("Specific flow against density")
    ax1.set_ylim(0, 1.5)
    ax2.set_ylim(0, max(2.5, float(np.nanmax(rho * v)) + 0.3))
    ax1.legend(loc="upper right", fontsize=9)
    ax2.legend(loc="upper left", fontsize=9)
    fig.suptitle(
        "Fundamental diagram at held densities: a 40 m x 4 m corridor, periodic in x, everyone walking east; "
        "read in a 10 m area, 10-30 s",
        fontsize=10,
    )
    fig.text(
        0.5,
        0.01,
        f"Shaded: above {AGREES_UP_TO:g} P/m² the social force model leaves Weidmann's curve: stop-and-go at "
        "2.5-3 P/m² (slower), a packed block that slides as a whole at 3.5-4 P/m² (faster).",
        ha="center",
        fontsize=8.5,
        color="0.25",
    )
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.stem + ".tmp" + out.suffix)
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(out)


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, default=FIGURE, help="where the fundamental diagram PNG goes")
    p.add_argument("--densities", type=float, nargs="+", default=list(DENSITIES), help="P/m² to fill at")
    p.add_argument("--no-rimea9", dest="rimea9", action="store_false", help="skip RiMEA 9 (about a minute)")
    args = p.parse_args(argv)
    rows = table(args.rimea9)
    print("| check | guideline | antmarch | within |")
    print("|---|---|---|---|")
    for name, ref, ours, ok in rows:
        print(f"| {name} | {ref} | {ours} | {'yes' if ok else 'NO'} |")
    fd = crowd.run_fundamental_diagram(densities=tuple(args.densities))
    print(
        "\n| set density (P/m²) | measured density | speed (m/s) | Weidmann (m/s) | specific flow (P/(m s)) "
        "| worst overlap (cm) |"
    )
    print("|---|---|---|---|---|---|")
    for r in fd:
        w = float(crowd.weidmann_speed(r["density"]))
        print(
            f"| {r['set']:.1f} | {r['density']:.2f} | {r['speed']:.2f} | {w:.2f} | {r['specific_flow']:.2f} "
            f"| {100 * r['overlap']:.1f} |"
        )
    plot(fd, args.out)
    print(f"\nwrote {args.out}")
    return {"table": rows, "fundamental_diagram": fd}


if __name__ == "__main__":
    main()
