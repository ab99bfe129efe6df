#!/usr/bin/env python3
"""Flies a `mavid export jsbsim` aircraft in JSBSim (Python package 1.3) from a mavid trim
with a control CSV, and compares it with `mavid simulate`'s CSV of the same flight.

    fly.py AIRCRAFT_PATH MODEL TRIM.json CONTROLS.csv MAVID.csv REPORT.json [JSBSIM_OUT.csv]

TRIM.json is `mavid trim --json`; CONTROLS.csv has t, de_l, de_r, dr, thr, each row held
until the next (mavid simulate --between-samples hold); MAVID.csv is mavid simulate's output
at 100 Hz. JSBSim runs at 1 kHz. Writes REPORT.json (JSBSim prints its banner on stdout): per state the largest
|JSBSim - mavid|, the swing (max - min of mavid's trajectory) and their ratio; the inertia
tensor JSBSim built; the start JSBSim took from the ic/ properties.
"""

import json
import math
import sys

import jsbsim
import numpy as np

DT = 1e-3
M_PER_FT = 0.3048
KG_M2_PER_SLUG_FT2 = 14.593902937206364 * M_PER_FT * M_PER_FT
# Adams-Bashforth 3 for the four integrators (JSBSim's default rotational-rate integrator,
# rectangular Euler, is first order: about 1.5 % of the swing off at 1 kHz).
AB3 = 4
INTEGRATORS = ["rate/rotational", "rate/translational", "position/rotational",
               "position/translational"]
STATES = ["V", "alpha", "beta", "p", "q", "r", "phi", "theta", "psi", "n", "e", "h"]


def read_csv(path):
    """A CSV with a header row as a dict of numpy columns."""
    with open(path) as f:
        header = f.readline().strip().split(",")
    data = np.genfromtxt(path, delimiter=",", skip_header=1, ndmin=2)
    return {name: data[:, i] for i, name in enumerate(header)}


def load(aircraft_path, model):
    """An FGFDMExec with the model loaded at 1 kHz (dt is set before loading, so the FCS
    components take it), Adams-Bashforth 3 integrators."""
    fdm = jsbsim.FGFDMExec(None)
    fdm.set_debug_level(0)
    fdm.set_dt(DT)
    fdm.set_aircraft_path(aircraft_path)
    if not fdm.load_model(model):
        raise SystemExit(f"JSBSim could not load {model} from {aircraft_path}")
    for k in INTEGRATORS:
        fdm[f"simulation/integrator/{k}"] = AB3
    return fdm


def set_commands(fdm, de_l, de_r, dr, thr):
    fdm["fcs/de_l-cmd-rad"] = de_l
    fdm["fcs/de_r-cmd-rad"] = de_r
    fdm["fcs/dr-cmd-rad"] = dr
    fdm["fcs/thr-cmd-norm"] = thr


def start(fdm, trim, controls):
    """The mavid trim as JSBSim initial conditions; the first control row as the commands.
    The trim status is on during run_ic so that delay lines start full of the trim command."""
    v, a, b = trim["speed"], trim["alpha"], trim["beta"]
    fdm["ic/lat-geod-deg"] = 0.0
    fdm["ic/long-gc-deg"] = 0.0
    fdm["ic/h-sl-ft"] = trim["altitude"] / M_PER_FT
    fdm["ic/phi-rad"] = trim["phi"]
    fdm["ic/theta-rad"] = trim["theta"]
    fdm["ic/psi-true-rad"] = trim["psi"]
    fdm["ic/u-fps"] = v * math.cos(a) * math.cos(b) / M_PER_FT
    fdm["ic/v-fps"] = v * math.sin(b) / M_PER_FT
    fdm["ic/w-fps"] = v * math.sin(a) * math.cos(b) / M_PER_FT
    fdm["ic/p-rad_sec"] = trim["p"]
    fdm["ic/q-rad_sec"] = trim["q"]
    fdm["ic/r-rad_sec"] = trim["r"]
    set_commands(fdm, *(controls[k][0] for k in ("de_l", "de_r", "dr", "thr")))
    fdm.set_trim_status(True)
    if not fdm.run_ic():
        raise SystemExit("JSBSim run_ic failed")
    fdm.set_trim_status(False)


def sample(fdm, h0):
    """The compared states in mavid's units (SI, rad); n, e from latitude and longitude on
    the sphere (radius + start altitude)."""
    r = 6_371_000.0 + h0
    return {
        "V": fdm["velocities/vt-fps"] * M_PER_FT,
        "alpha": fdm["aero/alpha-rad"],
        "beta": fdm["aero/beta-rad"],
        "p": fdm["velocities/p-rad_sec"],
        "q": fdm["velocities/q-rad_sec"],
        "r": fdm["velocities/r-rad_sec"],
        "phi": fdm["attitude/phi-rad"],
        "theta": fdm["attitude/theta-rad"],
        "psi": fdm["attitude/psi-rad"],
        "n": fdm["position/lat-geod-rad"] * r,
        "e": fdm["position/long-gc-rad"] * r,
        "h": fdm["position/h-sl-meters"],
    }


def fly(fdm, controls, duration, h0):
    """Runs at DT with the control row in force at mid-step (as mavid simulate does) and
    samples at 100 Hz."""
    t_rows = controls["t"]
    every = 10
    steps = int(round(duration / DT))
    out = [sample(fdm, h0)]
    for k in range(steps):
        mid = k * DT + 0.5 * DT
        i = max(0, int(np.searchsorted(t_rows, mid, side="right")) - 1)
        set_commands(fdm, *(controls[c][i] for c in ("de_l", "de_r", "dr", "thr")))
        fdm.run()
        if (k + 1) % every == 0:
            out.append(sample(fdm, h0))
    return {s: np.array([o[s] for o in out]) for s in STATES}


def inertia(fdm):
    """The body-axis inertia tensor JSBSim uses (kg m^2). Its inertia/ properties show the
    tensor's elements as -J12, +J13, -J23."""
    g = lambda k: fdm[f"inertia/{k}-slugs_ft2"] * KG_M2_PER_SLUG_FT2
    return [
        [g("ixx"), -g("ixy"), g("ixz")],
        [-g("ixy"), g("iyy"), -g("iyz")],
        [g("ixz"), -g("iyz"), g("izz")],
    ]


def compare(jsb, mav):
    """Per state: max |JSBSim - mavid|, mavid's swing, their ratio (psi unwrapped)."""
    n = min(len(jsb["V"]), len(mav["V"]))
    report = {}
    for s in STATES:
        a, b = jsb[s][:n], mav[s][:n]
        if s == "psi":
            a, b = np.unwrap(a), np.unwrap(b)
            a = a - 2 * math.pi * round((a[0] - b[0]) / (2 * math.pi))
        err = float(np.max(np.abs(a - b)))
        swing = float(np.max(b) - np.min(b))
        report[s] = {"max_error": err, "swing": swing, "ratio": err / swing if swing > 0 else 0.0}
    return report, n


def main():
    aircraft_path, model, trim_path, controls_path, mavid_path, report_path = sys.argv[1:7]
    with open(trim_path) as f:
        trim = json.load(f)
    controls = read_csv(controls_path)
    mav = read_csv(mavid_path)
    duration = float(mav["t"][-1] - mav["t"][0])
    fdm = load(aircraft_path, model)
    start(fdm, trim, controls)
    initial = sample(fdm, trim["altitude"])
    jsb = fly(fdm, controls, duration, trim["altitude"])
    if len(sys.argv) > 7:
        with open(sys.argv[7], "w") as f:
            f.write("t," + ",".join(STATES) + "\n")
            for i in range(len(jsb["V"])):
                f.write(f"{i * 10 * DT:.3f}," + ",".join(f"{jsb[s][i]:.9g}" for s in STATES) + "\n")
    report, n = compare(jsb, {s: mav[s] for s in STATES})
    result = json.dumps({
        "samples": n,
        "states": report,
        "initial": initial,
        "inertia_kg_m2": inertia(fdm),
        "rho_kg_m3": fdm["atmosphere/rho-slugs_ft3"] * 14.593902937206364 / M_PER_FT**3,
        "gravity_m_s2": fdm["accelerations/gravity-ft_sec2"] * M_PER_FT,
    }, indent=1)
    with open(report_path, "w") as f:
        f.write(result + "\n")


if __name__ == "__main__":
    main()
