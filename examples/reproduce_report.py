"""Run the report's simulation start and its three experiment starts; print a Markdown table.

Seed controller with the report's gains; each epipole source; at 10 Hz and at the report's
1 Hz, both with one sample of delay. Each run's folder (log, figures, summary) goes under
``OUT`` (default ``runs/reproduction``).

Run: ``python examples/reproduce_report.py [OUT] [--fidelity image] [--sources homography,rig]``
"""

import argparse
from pathlib import Path

from hbvs.config import resolve_config
from hbvs.sim.run import simulate

STARTS = [(0.12, -0.40, 20.0), (0.05, -0.45, 10.0), (0.05, -0.50, 5.0), (0.05, -0.30, 20.0)]
RATES = [10.0, 1.0]

ap = argparse.ArgumentParser()
ap.add_argument("out", nargs="?", type=Path, default=Path("runs/reproduction"))
ap.add_argument("--fidelity", default="image", choices=["model", "points", "image"])
ap.add_argument("--sources", default="homography,fundamental,rig")
args = ap.parse_args()
sources = args.sources.split(",") if args.fidelity != "model" else ["exact"]

print(f"Fidelity: {args.fidelity}. Seed controller, one sample of delay.\n")
print("| start (x m, z m, phi deg) | epipoles | rate | case | ended | time (s) | error (mm, deg) |")
print("|---|---|---|---|---|---|---|")
for x, z, phi in STARTS:
    for source in sources:
        for rate in RATES:
            over = {
                "controller": {"name": "seed"},
                "fidelity": args.fidelity,
                "start": {"x_m": x, "z_m": z, "phi_deg": phi},
                "loop": {"rate_hz": rate, "delay_samples": 1, "duration_s": 90},
            }
            if source != "exact":
                over["vision"] = {"epipoles": source}
                over["scene"] = {"rig": source == "rig"}
            name = f"{args.fidelity}_{source}_x{x:+.2f}_z{z:+.2f}_phi{phi:+.0f}_{rate:g}hz"
            s = simulate(resolve_config(overrides=over), args.out / name)
            e = s["final_error"]
            verdict = "reached" if s["reached_target"] else "NOT reached"
            print(
                f"| ({x}, {z}, {phi:g}) | {source} | {rate:g} Hz | {s['case'] or '-'} | "
                f"{s['stop_reason']}, {verdict} | {s['sim_time_s']:.1f} | "
                f"{e['position_m'] * 1000:.1f}, {e['heading_deg']:.2f} |",
                flush=True,
            )
