"""Run the report's simulation start and its three experiment starts; print a Markdown table.

Model fidelity (closed-form homography, exact epipoles), seed controller with the report's
gains, at 10 Hz and at the report's 1 Hz with one sample of delay. Each run's folder (log,
figures, summary) goes under ``OUT`` (default ``runs/reproduction``).

Run: ``python examples/reproduce_report.py [OUT]``
"""

import sys
from pathlib import Path

from hbvs.config import resolve_config
from hbvs.sim.run import simulate

STARTS = [(0.12, -0.40, 20.0), (0.05, -0.45, 10.0), (0.05, -0.50, 5.0), (0.05, -0.30, 20.0)]
RATES = [(10.0, 1), (1.0, 1)]

out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("runs/reproduction")
print("| start (x m, z m, phi deg) | rate, delay | case | ended | time (s) | error (mm, deg) |")
print("|---|---|---|---|---|---|")
for x, z, phi in STARTS:
    for rate, delay in RATES:
        cfg = resolve_config(
            overrides={
                "start": {"x_m": x, "z_m": z, "phi_deg": phi},
                "loop": {"rate_hz": rate, "delay_samples": delay, "duration_s": 120},
            }
        )
        folder = out / f"x{x:+.2f}_z{z:+.2f}_phi{phi:+.0f}_{rate:g}hz"
        s = simulate(cfg, folder)
        e = s["final_error"]
        verdict = "reached" if s["reached_target"] else "NOT reached"
        print(
            f"| ({x}, {z}, {phi:g}) | {rate:g} Hz, {delay} | {s['case']} | {s['stop_reason']}, "
            f"{verdict} | {s['sim_time_s']:.1f} | {e['position_m'] * 1000:.1f}, "
            f"{e['heading_deg']:.2f} |"
        )
