#!/usr/bin/env python3
"""Writes c182_q1_texport.txt from iff-gsc_q1-Cx.mat (both in this folder).

The layout is the one Tornado 136's `texport.m` writes ("Export simple state results to
textfile"): `%` section headers, one `%f` value per line followed by TAB and `% name`, control
derivatives as TAB-separated rows (one column per control surface), then the span load. As
texport.m does, the "Pitch rate derivatives" block repeats the roll-rate (`*_P`) values and
labels: the real `*_Q` values are only in the .mat. Needs scipy (`pip install scipy`).
"""
import sys
from pathlib import Path

import numpy as np
import scipy.io as sio

HERE = Path(__file__).resolve().parent
SEP = "%--------------------------------------------- "


def block(lines, r, names):
    for group in (names[:3], names[3:]):
        for n in group:
            lines.append(f"{getattr(r, n):f}\t    % {n} ")
        lines.append("")


def row(values, label):
    return "".join(f"{v:f} \t" for v in np.ravel(values, order="F")) + f"\t    % {label} "


def main():
    m = sio.loadmat(HERE / "iff-gsc_q1-Cx.mat", squeeze_me=True, struct_as_record=False)
    r, s, ref = m["results"], m["state"], m["ref"]
    out = ["%Tornado exported result data. ", "%Date:" + r.rundate.split()[0], "%JID:q1", SEP]
    out += ["%Solution condition: ", "", f"{r.dwcond:f}\t    % Solver numerical condition. ", ""]
    out += [SEP, "%State: ", ""]
    out += [f"{s.AS:f}\t    % Airspeed ", f"{s.alpha:f}\t    % Angle of attack, [rad] "]
    out += [f"{s.betha:f}\t    % Angle of sideslip, [rad] ", ""]
    out += [f"{s.P:f}\t    % Roll rate, [rad/s] ", f"{s.Q:f}\t    % Pitch rate, [rad/s] "]
    out += [f"{s.R:f}\t    % Yaw rate, [rad/s] ", ""]
    out += [f"{s.rho:f}\t    % Air density, [kg/m^3] ", f"{s.ALT:f}\t    % Altitude, [m] "]
    out += [f"{s.pgcorr:f}\t    % Prandtl-Glauert correction enabled, [1/0] ", ""]
    out += [SEP, "%Reference units: ", ""]
    out += [f"{ref.S_ref:f}\t    % Reference area, [m^2] ", f"{ref.C_mac:f}\t    % Mean Aero Chord, [m] "]
    out += [f"{ref.b_ref:f}\t    % Reference span, [m] ", ""]
    out += [SEP, "%Coefficients: ", ""]
    block(out, r, ["CL", "CD", "CY", "Cl", "Cm", "Cn"])
    out += [f"{r.CX:f}\t    % CX ", f"{r.CY:f}\t    % CY ", f"{r.CZ:f}\t    % CZ ", ""]
    for title, sfx in [("Alpha", "a"), ("Beta", "b"), ("Roll rate", "P"), ("Pitch rate", "P"), ("Yaw rate", "R")]:
        out += [SEP, f"%{title} derivatives: ", ""]
        block(out, r, [f"{c}_{sfx}" for c in ["CL", "CD", "CY", "Cl", "Cm", "Cn"]])
    out += [SEP, "%Control surface deflection derivatives: ", "%CS   #1     #2     #3     ... ", ""]
    for group in (["CL", "CD", "CY"], ["Cl", "Cm", "Cn"]):
        out += [row(getattr(r, f"{c}_d"), f"{c}_d") for c in group]
        if group[0] == "CL":
            out.append("")
    out += [SEP, "%Spanload: ", "%Station 1 2 3 4...n ", ""]
    out += [row(r.ystation, "Span station"), row(r.ForcePerMeter, "Force Per Meter [N/m]")]
    out += [row(r.CL_local, "Spanwise local CL [-/m]"), "", "End of file"]
    (HERE / "c182_q1_texport.txt").write_text("\n".join(out) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
