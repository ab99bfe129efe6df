#!/usr/bin/env python3
"""The peer of `mavid identify AIRCRAFT --log LOG --method ee`, written with pandas + numpy:
read the log, smooth and differentiate by Fourier (one fixed cutoff for every channel: no
cutoff search, which favours the peer), form the six measured coefficients and the
regressors of the aircraft file's terms, and solve six least-squares fits (ordinary sigmas:
no coloured-residual correction, again in the peer's favour). Prints the estimates as JSON.

Usage: identify_ee.py AIRCRAFT.toml LOG.csv [--cutoff HZ]
"""
import json
import sys
import tomllib

import numpy as np
import pandas as pd

G0 = 9.80665
CUTOFF_HZ = 10.0


def fourier(x, dt, cutoff, derivative=False):
    """Fourier smoothing with the end-to-end line removed first (so the transform sees no
    jump where the record wraps): values and, when asked, the time derivative."""
    n = len(x)
    line = x[0] + (x[-1] - x[0]) * np.arange(n) / (n - 1)
    spec = np.fft.rfft(x - line)
    f = np.fft.rfftfreq(n, dt)
    spec[f > cutoff] = 0.0
    smooth = np.fft.irfft(spec, n) + line
    if not derivative:
        return smooth, None
    slope = (x[-1] - x[0]) / ((n - 1) * dt)
    return smooth, np.fft.irfft(spec * (2j * np.pi * f), n) + slope


def regressor(term, reg):
    """The column of a term such as "alpha^2*de_sym" ("1" is the constant)."""
    out = np.ones(len(reg["alpha"]))
    if term == "1":
        return out
    for factor in term.split("*"):
        name, _, power = factor.partition("^")
        out = out * reg[name] ** (int(power) if power else 1)
    return out


def main():
    args = sys.argv[1:]
    cutoff = CUTOFF_HZ
    if "--cutoff" in args:
        k = args.index("--cutoff")
        cutoff = float(args[k + 1])
        del args[k : k + 2]
    with open(args[0], "rb") as f:
        ac = tomllib.load(f)
    log = pd.read_csv(args[1])
    t = log["t"].to_numpy()
    dt = (t[-1] - t[0]) / (len(t) - 1)
    sm = {}
    for c in ["V", "alpha", "beta", "ax", "ay", "az"]:
        sm[c], _ = fourier(log[c].to_numpy(), dt, cutoff)
    rate_dot = {}
    for c in ["p", "q", "r"]:
        sm[c], rate_dot[c] = fourier(log[c].to_numpy(), dt, cutoff, derivative=True)
    geo, mass, prop = ac["geometry"], ac["mass"], ac["propulsion"]
    s, b, cbar, m = geo["S"], geo["b"], geo["c"], mass["m"]
    rho = log["rho"].to_numpy() if "rho" in log else np.full(len(t), 1.225)
    v, alpha = sm["V"], sm["alpha"]
    thr = log["thr"].to_numpy()
    qs = 0.5 * rho * v * v * s
    thrust = thr * (prop["T0"] + v * (prop.get("T1", 0.0) + v * prop.get("T2", 0.0)))
    x = (m * sm["ax"] - thrust) / qs
    z = m * sm["az"] / qs
    coef = {
        "CL": x * np.sin(alpha) - z * np.cos(alpha),
        "CD": -x * np.cos(alpha) - z * np.sin(alpha),
        "CY": m * sm["ay"] / qs,
    }
    j = np.array(
        [
            [mass["Ixx"], -mass.get("Ixy", 0.0), -mass.get("Ixz", 0.0)],
            [-mass.get("Ixy", 0.0), mass["Iyy"], -mass.get("Iyz", 0.0)],
            [-mass.get("Ixz", 0.0), -mass.get("Iyz", 0.0), mass["Izz"]],
        ]
    )
    w = np.stack([sm["p"], sm["q"], sm["r"]], axis=1)
    wdot = np.stack([rate_dot["p"], rate_dot["q"], rate_dot["r"]], axis=1)
    moment = wdot @ j.T + np.cross(w, w @ j.T)
    coef["Cl"] = moment[:, 0] / (qs * b)
    coef["Cm"] = moment[:, 1] / (qs * cbar)
    coef["Cn"] = moment[:, 2] / (qs * b)
    de_l, de_r = log["de_l"].to_numpy(), log["de_r"].to_numpy()
    reg = {
        "alpha": alpha,
        "beta": sm["beta"],
        "p_hat": sm["p"] * b / (2 * v),
        "q_hat": sm["q"] * cbar / (2 * v),
        "r_hat": sm["r"] * b / (2 * v),
        "de_sym": (de_l + de_r) / 2,
        "de_asy": (de_l - de_r) / 2,
        "dr": log["dr"].to_numpy(),
        "thr": thr,
    }
    out = {}
    for name, y in coef.items():
        terms = [a["term"] for a in ac["aero"] if a["coef"] == name]
        if not terms:
            continue
        a = np.stack([regressor(term, reg) for term in terms], axis=1)
        theta, _, _, _ = np.linalg.lstsq(a, y, rcond=None)
        resid = y - a @ theta
        s2 = resid @ resid / (len(y) - len(terms))
        sigma = np.sqrt(np.diag(s2 * np.linalg.inv(a.T @ a)))
        out[name] = [
            {"term": term, "value": th, "sigma": sg}
            for term, th, sg in zip(terms, theta, sigma)
        ]
    json.dump(out, sys.stdout, indent=1)
    print()


if __name__ == "__main__":
    main()
