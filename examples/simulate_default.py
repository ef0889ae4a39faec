"""Simulate the report's start with the library API and print where the robot ended.

Run: ``python examples/simulate_default.py``
"""

from hbvs.config import resolve_config
from hbvs.sim.run import simulate

config = resolve_config(overrides={"start": {"x_m": 0.12, "z_m": -0.40, "phi_deg": 20.0}})
summary = simulate(config)  # no run folder: nothing written
err = summary["final_error"]
print(f"{summary['stop_reason']} after {summary['sim_time_s']:.1f} s, case {summary['case']}")
print(f"final error {err['position_m'] * 1000:.2f} mm, {err['heading_deg']:.3f} deg")
