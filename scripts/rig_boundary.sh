#!/usr/bin/env bash
# The realisable Hamiltonian law on the paper case behind a real rig's loop
# (examples/rig-loop.toml): where does it stop holding the surface and pressing?
# Each element of the loop alone on the ideal paper case (examples/choi1998.toml),
# swept with `flexarm sweep`, then the rig's loop whole. Results and wall time
# in docs/controller.md, "The loop of a real rig".
#
#     bash scripts/rig_boundary.sh [FLEXARM_BIN] [OUTDIR]
#
# A run "holds and presses" when it reaches sim.duration, touches, lifts off no
# more often than the ideal run (once: the plastic impact's rebound before the
# law settles), and its steady force error (the last 3 s) has |mean| <= 5 % and
# RMS <= 10 % of the set force F* (2.31 N here).
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BIN=${1:-$ROOT/target/release/flexarm}
OUT=${2:-$(mktemp -d)}
mkdir -p "$OUT"
PAPER="$ROOT/examples/choi1998.toml"
RIG="$ROOT/examples/rig-loop.toml"
METRICS='["first_touch_s", "lift_offs", "steady_force_error_mean_n", "steady_force_error_rms_n", "normal_force_mean_n", "tau1_peak_nm", "tau2_peak_nm"]'
ACT='torque_constant = [1.0, 1.0], current_limit = [1000.0, 1000.0]'

sweep() { # name scenario grid-lines...
    local name=$1 scenario=$2
    shift 2
    {
        echo "scenario = \"$scenario\""
        echo "metrics = $METRICS"
        echo "[grid]"
        printf '%s\n' "$@"
    } > "$OUT/$name.toml"
    "$BIN" sweep "$OUT/$name.toml" -o "$OUT/$name.csv" --force -j 2 >/dev/null 2>&1 || true
}

start=$(date +%s.%N)
sweep ideal "$PAPER" '"sim.duration" = [15.0]'
sweep gauge "$PAPER" '"sensors.strain_gauge.noise_std" = [1e-5, 1e-4, 5e-4, 1e-3, 3e-3, 1e-2, 3e-2, 1e-1]'
sweep encoder "$PAPER" '"sensors.joint_angle.resolution" = [1.534e-5, 3.068e-5, 1e-4, 3e-4, 1e-3, 3e-3, 1e-2]'
sweep rate_filter "$PAPER" \
    '"sensors.joint_rate" = [{ source = "difference" }, { source = "difference", cutoff_hz = 2000.0, damping = 0.9 }, { source = "difference", cutoff_hz = 1000.0, damping = 0.9 }, { source = "difference", cutoff_hz = 400.0, damping = 0.9 }, { source = "difference", cutoff_hz = 200.0, damping = 0.9 }, { source = "difference", cutoff_hz = 100.0, damping = 0.9 }, { source = "difference", cutoff_hz = 40.0, damping = 0.9 }]'
# The computation delay in steps of 0.2 ms: the law sampled at 5 kHz.
sweep delay "$PAPER" '"controller.rate_hz" = [5000.0]' '"sim.dt" = [2e-4]' \
    "\"actuator\" = [{ $ACT, delay_periods = 0 }, { $ACT, delay_periods = 1 }, { $ACT, delay_periods = 2 }, { $ACT, delay_periods = 3 }, { $ACT, delay_periods = 4 }, { $ACT, delay_periods = 5 }]"
sweep force_delay "$PAPER" '"sensors.force.delay_periods" = [1, 2, 5, 10, 20, 50]'
sweep force_noise "$PAPER" '"sensors.force.noise_std" = [0.01, 0.03, 0.1, 0.3, 1.0]'
# The rig's loop whole, then with the delay or the rate filter removed.
sweep rig "$RIG" '"actuator.delay_periods" = [0, 1]' \
    '"sensors.joint_rate" = [{ source = "difference", cutoff_hz = 40.0, damping = 0.9 }, { source = "difference", cutoff_hz = 400.0, damping = 0.9 }, { source = "true" }]'
end=$(date +%s.%N)

python3 - "$OUT" <<'PY'
import csv, sys, glob, os
out = sys.argv[1]
F = 2.3094  # the paper case's set force F*, N (lambda* = 1 in joint form)
ideal = list(csv.DictReader(open(os.path.join(out, "ideal.csv"))))[0]
ideal_lifts = float(ideal["lift_offs"])
print(f"ideal paper case: lift-offs {ideal_lifts:g}, F err mean {float(ideal['steady_force_error_mean_n']):.3g} rms {float(ideal['steady_force_error_rms_n']):.3g} N")
for name in ["gauge", "encoder", "rate_filter", "delay", "force_delay", "force_noise", "rig"]:
    rows = list(csv.DictReader(open(os.path.join(out, name + ".csv"))))
    print(f"## {name}")
    keys = [k for k in rows[0] if k not in ("run", "ok", "error", "wall_time_s") and not k.endswith(("_n", "_s", "_nm", "offs"))]
    for r in rows:
        x = lambda k: float(r[k]) if r.get(k) not in (None, "") else None
        touched = x("first_touch_s") is not None
        mean, rms, lifts = x("steady_force_error_mean_n"), x("steady_force_error_rms_n"), x("lift_offs")
        holds = r["ok"] == "true" and touched and lifts <= ideal_lifts and mean is not None and abs(mean) <= 0.05 * F and rms <= 0.10 * F
        err = (r["error"] or "")[:70]
        fmt = lambda v: "-" if v is None else f"{v:.3g}"
        print(" | ".join([r[k] for k in keys] + [("holds" if holds else "FAILS"), f"touch {fmt(x('first_touch_s'))}", f"lift-offs {fmt(lifts)}", f"F err mean {fmt(mean)} rms {fmt(rms)} N", err]))
PY
echo "wall time: $(python3 -c "print(f'{$end - $start:.1f}')") s (results in $OUT)"
