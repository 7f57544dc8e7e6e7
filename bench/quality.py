#!/usr/bin/env python3
"""Quality benchmark: gls's variants side by side with the smoothers users know, on noisy meshes
with ground truth (issues 12 and 13).

Cases:
  - the four pairs of ../shared/data/quality/ (noise along the normals), with the best figure
    of the seven published methods in its PEERS.md;
  - shared scans and CAD models with Gaussian noise in random directions (uniform direction,
    length N(0, sigma), sigma in the clean mesh's mean edge lengths h, seed 1);
  - `gls synth` shapes with noise along the normals at several levels: a torus at 0.05 h
    (low noise), cubes at 0.1 and 0.5 h, the "8", and the CAD-style fanned plate and cylinder.
Methods: gls defaults (lambda from the noise); gls --lambda 0.05 (the default before); gls
--features auto; gls --weights uniform and cotangent; gls --lambda sure; OpenMesh's Jacobi
Laplace (20 iterations, bench/openmesh_smooth.cpp); Open3D's Taubin (10 iterations, lambda 0.5,
mu -0.53) and Laplacian (10 iterations, lambda 0.5). Each peer is also shown at the iteration
count from {1, 2, 3, 5, 10, 20, 50, 100} that is best for that mesh (chosen with the ground
truth, which a user does not have: an upper bound on what tuning gets).
Figures, from `gls compare RESULT CLEAN`: normal = mean angle between result and clean face
normals (degrees); surf = RMS distance of the result's vertices to the clean surface (h);
offset = mean signed distance along the clean normals (h, negative = shrinkage); seconds =
wall time of the smoothing run (gls and OpenMesh: the whole process, file to file; Open3D: the
filter call only, in this process).

  PYTHONPATH=build/python python3 bench/quality.py [--build build] [--data ../shared/data]
      [--quick] [--cases NAME,...] [--work DIR]
--quick leaves out the sweeps and the largest meshes. Needs python3-open3d, python3-numpy and
the gls Python module; gls_openmesh is used when it was built (libopenmesh-dev).
"""
import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time

import numpy as np

SWEEP = (1, 2, 3, 5, 10, 20, 50, 100)


def arguments():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    here = os.path.dirname(os.path.abspath(__file__))
    parser.add_argument("--build", default=os.path.join(here, "..", "build"))
    parser.add_argument("--data", default=os.path.join(here, "..", "..", "shared", "data"))
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--cases", default="")
    parser.add_argument("--work", default=None)
    return parser.parse_args()


def run(command):
    start = time.perf_counter()
    done = subprocess.run(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if done.returncode != 0:
        raise RuntimeError("%s failed (%d): %s" % (" ".join(command), done.returncode, done.stderr.strip()))
    return done.stdout, time.perf_counter() - start


class Bench:
    def __init__(self, args, work):
        self.build = os.path.abspath(args.build)
        self.gls = os.path.join(self.build, "gls")
        self.openmesh = os.path.join(self.build, "gls_openmesh")
        if not os.path.exists(self.openmesh):
            self.openmesh = None
        self.data = os.path.abspath(args.data)
        self.quick = args.quick
        self.work = work
        sys.path.insert(0, os.path.join(self.build, "python"))
        import gls  # noqa: E402  (from the build tree given)
        import open3d  # noqa: E402
        self.glsmodule = gls
        self.open3d = open3d

    def path(self, name):
        return os.path.join(self.work, name)

    def figures(self, result, clean):
        out, _ = run([self.gls, "compare", result, clean])
        report = json.loads(out)
        return report["normal_angle_degrees"], report["surface_rms_h"], report["mean_signed_offset_h"]

    def synth(self, shape, vertices, sigma, seed=1):
        noisy, clean = self.path("%s_%g_noisy.ply" % (shape, sigma)), self.path("%s_clean.ply" % shape)
        run([self.gls, "synth", shape, "--vertices", str(vertices), "--noise", str(sigma), "--seed", str(seed),
             "--out", noisy, "--clean", clean])
        return noisy, clean

    def random_noise(self, source, sigma, seed=1):
        """source with Gaussian noise of sigma h in uniformly random directions; its clean copy
        has the same (float64) vertices and faces."""
        mesh = self.glsmodule.read_ply(source)
        vertices, faces = mesh["vertices"], mesh["faces"]
        corners = np.asarray(faces)
        edges = np.concatenate([corners[:, [0, 1]], corners[:, [1, 2]], corners[:, [2, 0]]])
        h = np.linalg.norm(vertices[edges[:, 0]] - vertices[edges[:, 1]], axis=1).mean()
        rng = np.random.default_rng(seed)
        direction = rng.normal(size=vertices.shape)
        direction /= np.linalg.norm(direction, axis=1, keepdims=True)
        noisy = vertices + direction * rng.normal(0.0, sigma * h, size=(len(vertices), 1))
        stem = os.path.splitext(os.path.basename(source))[0]
        noisy_path, clean_path = self.path("%s_random%g_noisy.ply" % (stem, sigma)), self.path("%s_clean.ply" % stem)
        self.glsmodule.write_ply(noisy_path, noisy, corners)
        self.glsmodule.write_ply(clean_path, vertices, corners)
        return noisy_path, clean_path

    def gls_run(self, noisy, clean, options):
        out = self.path("gls_out.ply")
        _, seconds = run([self.gls, "smooth", noisy, out, "--quiet"] + options)
        return self.figures(out, clean) + (seconds,)

    def openmesh_run(self, noisy, clean, iterations):
        out = self.path("openmesh_out.ply")
        _, seconds = run([self.openmesh, noisy, out, "--iterations", str(iterations)])
        return self.figures(out, clean) + (seconds,)

    def open3d_run(self, mesh, clean, kind, iterations):
        o3d = self.open3d
        triangles = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(mesh["vertices"]),
                                              o3d.utility.Vector3iVector(np.asarray(mesh["faces"], dtype=np.int32)))
        start = time.perf_counter()
        if kind == "taubin":
            result = triangles.filter_smooth_taubin(number_of_iterations=iterations, lambda_filter=0.5, mu=-0.53)
        else:
            result = triangles.filter_smooth_laplacian(number_of_iterations=iterations, lambda_filter=0.5)
        seconds = time.perf_counter() - start
        out = self.path("open3d_out.ply")
        self.glsmodule.write_ply(out, np.asarray(result.vertices), mesh["faces"])
        return self.figures(out, clean) + (seconds,)

    def case(self, noisy, clean, sweep):
        """Rows (method, normal, surf, offset, seconds) for one noisy mesh."""
        rows = [("noisy input",) + self.figures(noisy, clean) + (None,)]
        rows.append(("gls (defaults)",) + self.gls_run(noisy, clean, []))
        rows.append(("gls --lambda 0.05 (the default before)",) + self.gls_run(noisy, clean, ["--lambda", "0.05"]))
        rows.append(("gls --features auto",) + self.gls_run(noisy, clean, ["--features", "auto"]))
        rows.append(("gls --weights uniform",) + self.gls_run(noisy, clean, ["--weights", "uniform"]))
        rows.append(("gls --weights cotangent",) + self.gls_run(noisy, clean, ["--weights", "cotangent"]))
        rows.append(("gls --lambda sure",) + self.gls_run(noisy, clean, ["--lambda", "sure"]))
        rows.append(("gls --lambda sure --features auto",) +
                    self.gls_run(noisy, clean, ["--lambda", "sure", "--features", "auto"]))
        peers = []
        if self.openmesh:
            peers.append(("OpenMesh Jacobi Laplace", 20, lambda n: self.openmesh_run(noisy, clean, n)))
        mesh = self.glsmodule.read_ply(noisy)  # once for every Open3D run of the case
        peers.append(("Open3D Taubin", 10, lambda n: self.open3d_run(mesh, clean, "taubin", n)))
        peers.append(("Open3D Laplacian", 10, lambda n: self.open3d_run(mesh, clean, "laplacian", n)))
        for name, default, method in peers:
            rows.append(("%s %d" % (name, default),) + method(default))
            if sweep:
                best = min(((n,) + method(n) for n in SWEEP), key=lambda row: row[1])
                rows.append(("%s, best of sweep (%d)" % (name, best[0]),) + best[1:])
        return rows


def published_best(data):
    """{case: (method, normal, surf, offset)}: the best published figure in PEERS.md."""
    best, case = {}, None
    path = os.path.join(data, "quality", "PEERS.md")
    if not os.path.exists(path):
        return best
    for line in open(path):
        cells = [cell.strip() for cell in line.strip().strip("|").split("|")]
        if len(cells) != 5 or not re.match(r"^-?[0-9.]+$", cells[2].replace("*", "")):
            continue
        if cells[0]:
            case = cells[0].split()[0]
        method = cells[1]
        if method in ("noisy", "gls"):
            continue
        figures = tuple(float(cell.replace("*", "")) for cell in cells[2:])
        if case not in best or figures[0] < best[case][1]:
            best[case] = (method,) + figures
    return best


def cases(bench):
    """(name, description, noisy, clean, published key or None) for each case, made lazily."""
    quality = os.path.join(bench.data, "quality")
    for name, what in (("rocker03", "mechanical part, 10K, normal noise 0.3 h"),
                       ("fertility03", "statue, 4.5K, normal noise 0.3 h"),
                       ("turbine02", "CT scan, 100K, normal noise 0.2 h"),
                       ("cube40k", "synthetic cube, 40K, normal noise 0.3 h")):
        if bench.quick and name == "turbine02":
            continue
        yield name, what, lambda n=name: (os.path.join(quality, n + "_noisy.ply"), os.path.join(quality, n + "_gt.ply")), name
    for source, what in (("rocker_arm", "mechanical part, 10K"), ("fertility_4k", "statue, 4.5K"),
                         ("cgal_fandisk_large", "CAD, sharp and curved, 16K"), ("cad_anchor_dense", "CAD, genus 4, 3.8K")):
        yield (source + "_random03", what + ", random-direction noise 0.3 h",
               lambda s=source: bench.random_noise(os.path.join(bench.data, s + ".ply"), 0.3), None)
    for shape, vertices, sigma, what in (("torus", 100000, 0.05, "torus, 100K, low noise"),
                                         ("cube", 40000, 0.1, "cube, 40K"), ("cube", 40000, 0.5, "cube, 40K"),
                                         ("eight", 40000, 0.3, 'the paper\'s "8", 40K'),
                                         ("plate", 8600, 0.3, "CAD-style fanned plate with holes, 8.6K"),
                                         ("cylinder", 8600, 0.3, "CAD-style fanned cylinder, 8.6K")):
        yield ("%s_%g" % (shape, sigma), "%s, normal noise %g h" % (what, sigma),
               lambda s=shape, v=vertices, g=sigma: bench.synth(s, v, g), None)


def main():
    args = arguments()
    with tempfile.TemporaryDirectory(prefix="gls_quality_", dir=args.work) as work:
        bench = Bench(args, work)
        wanted = set(filter(None, args.cases.split(",")))
        published = published_best(bench.data)
        uname = os.uname()
        print("# gls quality benchmark: %d cores, %s %s; figures as in ../shared/data/quality/PEERS.md\n"
              % (os.cpu_count(), uname.sysname, uname.release))
        summary = []
        for name, what, make, key in cases(bench):
            if wanted and name not in wanted:
                continue
            noisy, clean = make()
            rows = bench.case(noisy, clean, sweep=not bench.quick)
            print("## %s (%s)\n" % (name, what))
            print("| method | normal (deg) | surf (h) | offset (h) | seconds |")
            print("|---|---:|---:|---:|---:|")
            for method, normal, surf, offset, seconds in rows:
                print("| %s | %.2f | %.3f | %+.4f | %s |"
                      % (method, normal, surf, offset, "" if seconds is None else "%.2f" % seconds))
            if key in published:
                method, normal, surf, offset = published[key]
                print("| best published: %s (PEERS.md) | %.2f | %.3f | %+.4f | |" % (method, normal, surf, offset))
            print()
            variants = [row for row in rows if row[0].startswith("gls")]
            others = [row for row in rows[1:] if not row[0].startswith("gls")]
            if key in published:
                others.append((published[key][0] + " (PEERS.md)",) + published[key][1:] + (None,))
            summary.append((name, rows[1], min(variants, key=lambda row: row[1]),
                            min(others, key=lambda row: row[1]), min(others, key=lambda row: row[2])))
            sys.stdout.flush()
        print("## Summary\n")
        print("gls's defaults, its best variant, and the other method best by normal error and by")
        print("surface distance (each as normal deg / surf h / offset h).\n")
        print("| case | gls defaults | best gls variant | best other by normal | best other by surf |")
        print("|---|---|---|---|---|")
        brief = lambda row: "%.2f / %.3f / %+.3f" % row[1:4]
        for name, default, best_gls, by_normal, by_surf in summary:
            print("| %s | %s | %s: %s | %s: %s | %s: %s |" % (name, brief(default), best_gls[0], brief(best_gls),
                                                             by_normal[0], brief(by_normal), by_surf[0], brief(by_surf)))


if __name__ == "__main__":
    main()
