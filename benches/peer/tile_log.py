#!/usr/bin/env python3
"""Writes a long flight log for the whole-process timing: LOG tiled until it has N samples,
time running on (each copy starts one sample after the last one ended).

Usage: tile_log.py LOG.csv[.gz] N > OUT.csv
"""
import sys

import pandas as pd


def main():
    log = pd.read_csv(sys.argv[1])
    n_target = int(sys.argv[2])
    t = log["t"].to_numpy()
    span = t[-1] - t[0] + (t[-1] - t[0]) / (len(t) - 1)
    copies = []
    for r in range(-(-n_target // len(log))):
        copy = log.copy()
        copy["t"] = t + r * span
        copies.append(copy)
    pd.concat(copies).iloc[:n_target].to_csv(sys.stdout, index=False, float_format="%.6g")


if __name__ == "__main__":
    main()
