#!/usr/bin/env python3
"""Shrinkage study (issue 12): can GLS's bias be removed without giving back its noise?

GLS penalises |L x|^2, the curvature itself, so a curved surface ends slightly inside the
truth (mean signed offsets of -0.006 to -0.013 h on the organic scans at lambda 0.05, of which
about -0.011 h is there on the clean mesh alone). GLS is linear, x1 = H v, so its bias can be
estimated from its own residual: x2 = x1 + H_mu (v - x1), with H_mu GLS at lambda mu = g
lambda (g = 1 is Tukey's twicing, iterated Tikhonov; smaller g smooths the correction more).
With scipy, the oracle row solves for the clean mesh's own Laplacian as the target,
min |L x - L x_clean|^2 + lambda^2 |Z (x - v)|^2: what a perfect curvature estimate would give.

For every case of bench/quality.py (but the CAD fans) it prints mean face-normal error (deg),
RMS distance to the clean surface (h) and mean signed offset (h), as `gls compare` gives them.

  PYTHONPATH=build/python python3 bench/shrinkage.py [--build build] [--cases NAME,...]
"""
import argparse
import os
import sys
import tempfile

import numpy as np

here = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, here)
import quality  # noqa: E402  (its cases and figures)

FACTORS = (1.0, 0.5, 0.2, 0.1)


def oracle(vertices, faces, clean, lam):
    """x solving (L^T L + lam^2 Z^T Z) x = L^T L clean + lam^2 Z^T Z v (uniform weights), or
    None without scipy."""
    try:
        import scipy.sparse as sp
        import scipy.sparse.linalg as sla
    except ImportError:
        return None
    n = len(vertices)
    sides = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    sides = np.concatenate([sides, sides[:, ::-1]])
    ring = sp.csr_matrix((np.ones(len(sides)), (sides[:, 0], sides[:, 1])), shape=(n, n))
    ring.data[:] = 1.0
    degree = np.asarray(ring.sum(axis=1)).ravel()
    laplacian = (sp.identity(n) - sp.diags(1.0 / np.maximum(degree, 1)) @ ring).tocsr()
    m = len(faces)
    z = sp.csr_matrix((np.ones(3 * m), (np.repeat(np.arange(m), 3), faces.ravel())), shape=(m, n))
    solve = sla.factorized((laplacian.T @ laplacian + lam * lam * (z.T @ z)).tocsc())
    rhs = laplacian.T @ (laplacian @ clean) + lam * lam * (z.T @ (z @ vertices))
    return np.stack([solve(rhs[:, c]) for c in range(3)], axis=1)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--build", default=os.path.join(here, "..", "build"))
    parser.add_argument("--data", default=os.path.join(here, "..", "..", "shared", "data"))
    parser.add_argument("--cases", default="")
    args = parser.parse_args()
    args.quick, args.work = False, None
    wanted = set(filter(None, args.cases.split(",")))
    with tempfile.TemporaryDirectory(prefix="gls_shrinkage_") as work:
        args.work = work
        bench = quality.Bench(args, work)
        gls = bench.glsmodule
        out = os.path.join(work, "result.ply")

        def figures(positions, faces, clean):
            gls.write_ply(out, positions, faces)
            return "%.2f / %.3f / %+.4f" % bench.figures(out, clean)

        print("normal deg / surf h / offset h; lambda is the default's (auto)\n")
        print("| case | lambda | gls | " + " | ".join("x1 + H(%g lambda)" % g for g in FACTORS) + " | oracle |")
        print("|---|---|---|" + "---|" * (len(FACTORS) + 1))
        for name, _, make, _ in quality.cases(bench):
            if (wanted and name not in wanted) or name.startswith(("plate", "cylinder")):
                continue
            noisy, clean = make()
            mesh = gls.read_ply(noisy)
            vertices, faces = mesh["vertices"], np.asarray(mesh["faces"])
            lam = gls.smooth_file(noisy, out)["lambda"]
            x1 = gls.smooth(vertices, faces, lam=lam, weights="uniform")
            cells = [figures(x1, faces, clean)]
            for g in FACTORS:
                cells.append(figures(x1 + gls.smooth(vertices - x1, faces, lam=g * lam, weights="uniform"), faces, clean))
            best = oracle(vertices, faces, gls.read_ply(clean)["vertices"], lam)
            cells.append("(no scipy)" if best is None else figures(best, faces, clean))
            print("| %s | %.3f | %s |" % (name, lam, " | ".join(cells)))
            sys.stdout.flush()


if __name__ == "__main__":
    main()
