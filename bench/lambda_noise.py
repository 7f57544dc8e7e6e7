#!/usr/bin/env python3
"""The measurements behind `--lambda auto` (barycenter_weight_for_noise()): for meshes of
../shared/data with Gaussian noise of 0.02-0.5 h added along their normals and in random
directions, gls's noise estimate, the lambda of a grid from 0.01 to 1 with the least mean
face-normal error and the one with the least RMS distance to the clean mesh, and the figures
of lambda 0.05 (the paper's), of auto and of sure (Stein's risk search) beside them.

  PYTHONPATH=build/python python3 bench/lambda_noise.py [--build build] [--data ../shared/data]
      [--meshes rocker_arm,fertility_4k,...] [--sigmas 0.02,0.05,...] [--work DIR]

Prints one row per mesh, direction and noise level, then the mean of each rule's figures over
the grid's best and the worst ratio of auto's figures to 0.05's. About 15 minutes for the
default 8 meshes (4-26K vertices) on 2 cores. Needs python3-numpy and the gls Python module.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

import numpy as np

LAMBDAS = [0.01, 0.015, 0.02, 0.03, 0.05, 0.07, 0.1, 0.15, 0.2, 0.3, 0.5, 1.0]
MESHES = ("rocker_arm,fertility_4k,armadillo_remeshed_15k,happy_buddha_10k,xyzrgb_dragon_10k,kitten,"
          "cgal_fandisk_large,maxplanck_25k")


def arguments():
    here = os.path.dirname(os.path.abspath(__file__))
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--build", default=os.path.join(here, "..", "build"))
    parser.add_argument("--data", default=os.path.join(here, "..", "..", "shared", "data"))
    parser.add_argument("--meshes", default=MESHES)
    parser.add_argument("--sigmas", default="0.02,0.05,0.1,0.2,0.3,0.5")
    parser.add_argument("--work", default=None)
    return parser.parse_args()


def run(command):
    done = subprocess.run(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if done.returncode != 0:
        raise RuntimeError("%s failed (%d): %s" % (" ".join(command), done.returncode, done.stderr.strip()))
    return done.stdout


def vertex_normals(vertices, faces):
    normals = np.zeros_like(vertices)
    face_normals = np.cross(vertices[faces[:, 1]] - vertices[faces[:, 0]], vertices[faces[:, 2]] - vertices[faces[:, 0]])
    for k in range(3):
        np.add.at(normals, faces[:, k], face_normals)
    return normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-300)


def main():
    args = arguments()
    sys.path.insert(0, os.path.join(os.path.abspath(args.build), "python"))
    import gls  # noqa: E402  (from the build tree given)
    binary = os.path.join(os.path.abspath(args.build), "gls")
    work = args.work or tempfile.mkdtemp(prefix="gls_lambda_noise_")
    sigmas = [float(s) for s in args.sigmas.split(",")]
    out, report = os.path.join(work, "out.ply"), os.path.join(work, "report.json")

    def smoothed(noisy, clean, lam):
        run([binary, "smooth", noisy, out, "--quiet", "--lambda", str(lam), "--report", report])
        figures = json.loads(run([binary, "compare", out, clean]))
        chosen = json.load(open(report))
        return chosen["lambda"], chosen["noise_h"], figures["normal_angle_degrees"], figures["surface_rms_h"]

    rows = []
    print("%-22s %-6s %5s %6s | %7s %7s | %-22s %-22s %-22s %-22s" % (
        "mesh", "noise", "sigma", "est.", "best n", "best d", "0.05: normal / dist", "auto: lambda n / d",
        "sure: lambda n / d", "grid best n / d"))
    for name in args.meshes.split(","):
        mesh = gls.read_ply(os.path.join(args.data, name + ".ply"))
        vertices, faces = np.asarray(mesh["vertices"], dtype=float), np.asarray(mesh["faces"])
        sides = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
        h = np.linalg.norm(vertices[sides[:, 0]] - vertices[sides[:, 1]], axis=1).mean()
        clean = os.path.join(work, name + "_clean.ply")
        gls.write_ply(clean, vertices, faces)
        normals = vertex_normals(vertices, faces)
        for kind in ("normal", "random"):
            for sigma in sigmas:
                rng = np.random.default_rng(7)
                direction = normals
                if kind == "random":
                    direction = rng.normal(size=vertices.shape)
                    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
                noisy = os.path.join(work, "noisy.ply")
                gls.write_ply(noisy, vertices + direction * rng.normal(0.0, sigma * h, size=(len(vertices), 1)), faces)
                grid = [smoothed(noisy, clean, lam) for lam in LAMBDAS]
                auto, sure = smoothed(noisy, clean, "auto"), smoothed(noisy, clean, "sure")
                paper = grid[LAMBDAS.index(0.05)]
                best_n, best_d = min(grid, key=lambda g: g[2]), min(grid, key=lambda g: g[3])
                rows.append(dict(grid=grid, auto=auto, sure=sure, paper=paper))
                print("%-22s %-6s %5.2f %6.3f | %7g %7g | %9.2f / %-10.4f %6.3f %5.2f / %-6.4f %6.3f %5.2f / %-6.4f "
                      "%5.2f / %.4f" % (name, kind, sigma, auto[1], best_n[0], best_d[0], paper[2], paper[3], auto[0],
                                        auto[2], auto[3], sure[0], sure[2], sure[3], best_n[2], best_d[3]), flush=True)

    print("\nmean over the %d cases of each rule's figure / the grid's best (1 = always the best lambda):" % len(rows))
    for rule in ("paper", "auto", "sure"):
        normal = np.mean([r[rule][2] / min(g[2] for g in r["grid"]) for r in rows])
        distance = np.mean([r[rule][3] / min(g[3] for g in r["grid"]) for r in rows])
        print("  %-5s normal %.3f, distance %.3f" % ({"paper": "0.05"}.get(rule, rule), normal, distance))
    worst_n = max(r["auto"][2] / r["paper"][2] for r in rows)
    worst_d = max(r["auto"][3] / r["paper"][3] for r in rows)
    print("auto against 0.05, worst case: normal x%.3f, distance x%.3f" % (worst_n, worst_d))


if __name__ == "__main__":
    main()
