#!/usr/bin/python3
"""Tile a settled chute-sim state K times along the chute: a start file for a longer chute
with the same height and the same number of discs per length.

Reads the last frame of a chute-sim output (the smooth-bed chute of length L, bed fitted so
that it is periodic with spacing 2 R_S), writes an HDF5 start file in chute-sim's top-level
initial-file format (position, velocity, angular_velocity, radius, mass) with copy j shifted by
j L, and prints the chute.length_R for which chute-sim fits a bed of exactly K times the
original discs (L_K = K L, smooth bed spacing unchanged).
usage: make_start.py settled.h5 K out.h5 [--perturb SIGMA --seed S]
--perturb adds N(0, SIGMA) m/s to every velocity component (replicas for the energy scatter).
"""
import argparse

import h5py
import numpy as np

ap = argparse.ArgumentParser()
ap.add_argument("settled")
ap.add_argument("copies", type=int)
ap.add_argument("out")
ap.add_argument("--perturb", type=float, default=0.0)
ap.add_argument("--seed", type=int, default=0)
a = ap.parse_args()

f = h5py.File(a.settled, "r")
flow = f["particles/flow"]
pos = flow["position/value"][-1]
vel = flow["velocity/value"][-1]
om = flow["angular_velocity/value"][-1]
rad = flow["radius"][:]
mass = flow["mass"][:]
L = float(f["parameters"].attrs["chute_length_m"])
R = float(rad[0])
K = a.copies
shift = np.repeat(np.arange(K) * L, len(rad))
P = np.tile(pos, (K, 1))
P[:, 0] += shift
V = np.tile(vel, (K, 1))
if a.perturb > 0:
    V += np.random.default_rng(a.seed).normal(0.0, a.perturb, V.shape)
with h5py.File(a.out, "w") as g:
    g["position"] = P
    g["velocity"] = V
    g["angular_velocity"] = np.tile(om, K)
    g["radius"] = np.tile(rad, K)
    g["mass"] = np.tile(mass, K)
    g.attrs["source"] = a.settled
    g.attrs["copies"] = K
    g.attrs["chute_length_m"] = K * L
print(f"{K * len(rad)} {K * L / R!r}")
