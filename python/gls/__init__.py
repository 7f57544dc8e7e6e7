"""Global Laplacian Smoothing of triangle-mesh scans (Ji, Liu, Wang 2005), from NumPy.

    import gls
    smoothed = gls.smooth(vertices, faces)            # (n, 3) array in, (n, 3) array out
    smoothed_mesh = gls.smooth(open3d_mesh)           # an Open3D TriangleMesh in, one out
    report = gls.smooth_file("scan.ply", "out.ply")   # the CLI's run (out of core when needed)

Bad input raises ValueError, file problems OSError, with the messages the CLI prints. The solve
runs without the GIL; ``progress(stage, fraction)`` is called now and then during long solves.
"""

import json
import os
import re
import tempfile

import numpy as np

from . import _gls

__version__ = _gls.version
__all__ = ["smooth", "smooth_file", "detect_features", "read_ply", "write_ply", "parse_size"]


def _faces(faces, vertex_count):
    """Face offsets and indices of an (m, k) integer array or a list of polygons."""
    if isinstance(faces, np.ndarray) and faces.ndim == 2:
        if faces.shape[1] < 3:
            raise ValueError("faces: an (m, k) array needs k >= 3 corners, got shape %s" % (faces.shape,))
        if faces.size and (faces.min() < 0 or faces.max() >= vertex_count):
            raise ValueError("faces: indices must be in [0, %d)" % vertex_count)
        m, k = faces.shape
        return np.arange(0, m * k + 1, k, dtype=np.uint64), np.ascontiguousarray(faces, dtype=np.uint32).ravel()
    polygons = [np.asarray(face, dtype=np.int64).ravel() for face in faces]
    for i, face in enumerate(polygons):
        if len(face) < 3:
            raise ValueError("faces: face %d has %d corners (at least 3 are needed)" % (i, len(face)))
        if face.min() < 0 or face.max() >= vertex_count:
            raise ValueError("faces: face %d has an index outside [0, %d)" % (i, vertex_count))
    offsets = np.zeros(len(polygons) + 1, dtype=np.uint64)
    offsets[1:] = np.cumsum([len(face) for face in polygons])
    indices = np.concatenate(polygons).astype(np.uint32) if polygons else np.zeros(0, dtype=np.uint32)
    return offsets, indices


def _positions(vertices):
    array = np.asarray(vertices)
    if array.ndim != 2 or array.shape[1] != 3:
        raise ValueError("vertices: expected an (n, 3) array, got shape %s" % (array.shape,))
    if not np.issubdtype(array.dtype, np.floating):
        raise ValueError("vertices: expected float32 or float64, got %s" % array.dtype)
    if not np.all(np.isfinite(array)):
        raise ValueError("vertices: not every coordinate is a finite number")
    return array


def _mask(selection, n, what):
    """A per-vertex 0/1 mask from a boolean mask or an index list (None stays None)."""
    if selection is None:
        return None
    array = np.asarray(selection)
    if np.issubdtype(array.dtype, np.floating) and array.shape == (n,):
        array = array != 0  # a per-vertex property, as read_ply returns them: non-zero marks
    if array.dtype == bool:
        if array.shape != (n,):
            raise ValueError("%s: a boolean mask needs one value per vertex (%d), got shape %s" % (what, n, array.shape))
        return array.astype(np.uint8)
    indices = array.astype(np.int64).ravel()
    if indices.size and (indices.min() < 0 or indices.max() >= n):
        raise ValueError("%s: vertex indices must be in [0, %d)" % (what, n))
    mask = np.zeros(n, dtype=np.uint8)
    mask[indices] = 1
    return mask


def _is_open3d(mesh):
    return hasattr(mesh, "vertices") and hasattr(mesh, "triangles")


def smooth(vertices, faces=None, *, lam="auto", omega=5.0, features=None, fixed=None, weights="auto",
           threads=None, progress=None):
    """Smooths a mesh by Global Laplacian Smoothing.

    vertices: (n, 3) float64 or float32 array, or an Open3D TriangleMesh (then ``faces`` is
        left out and a new mesh of the same kind is returned, its vertex normals recomputed if
        it had them).
    faces: (m, 3) (or (m, k)) integer array, or a list of polygons of 3 or more corners.
    lam: lambda, the barycenter weight (larger keeps more detail; paper 0.03-0.3); "auto" (the
        default, as gls smooth): from the noise the mesh shows, 0.009 / noise within [0.05, 1];
        or "sure": the one with the least error by Stein's unbiased risk estimate (--lambda sure).
    omega: the feature weight (5 almost interpolates feature vertices).
    features: None; "auto" (sharp creases kept sharp and denoised); "pinned-auto" (the paper's
        point features, held); or a boolean mask (n,) or index list of feature vertices.
    fixed: boolean mask or index list of vertices held exactly where they are (a float array of
        one value per vertex, such as a property from read_ply, marks the non-zero ones).
    weights: "auto" (uniform, the paper's, or "smoothed-cotangent" when over 10% of the faces
        are long thin triangles), "uniform", "cotangent", "edge" or "smoothed-cotangent".
    threads: OpenMP threads for this call (None: all).
    progress: callable(stage, fraction), called now and then during long solves.
    Returns the smoothed (n, 3) positions in the input's float type (or a new Open3D mesh).
    """
    if _is_open3d(vertices):
        if faces is not None:
            raise ValueError("faces: an Open3D mesh carries its own triangles")
        mesh = vertices
        positions = smooth(np.asarray(mesh.vertices), np.asarray(mesh.triangles), lam=lam, omega=omega,
                           features=features, fixed=fixed, weights=weights, threads=threads, progress=progress)
        result = type(mesh)(mesh)
        result.vertices = type(mesh.vertices)(positions)
        if mesh.has_vertex_normals():
            result.compute_vertex_normals()
        return result
    array = _positions(vertices)
    if faces is None:
        raise ValueError("faces: needed (an (m, 3) array or a list of polygons)")
    n = array.shape[0]
    offsets, indices = _faces(faces, n)
    mode = "none"
    feature_mask = None
    if isinstance(features, str):
        if features not in ("auto", "pinned-auto", "none"):
            raise ValueError("features: '%s' is not auto, pinned-auto or none" % features)
        mode = features
    else:
        feature_mask = _mask(features, n, "features")
    rule = lam if isinstance(lam, str) else "given"
    if isinstance(lam, str) and lam not in ("auto", "sure"):
        raise ValueError("lam: '%s' is not a number, auto or sure" % lam)
    result = _gls.smooth(np.ascontiguousarray(array, dtype=np.float64), offsets, indices,
                         0.0 if rule != "given" else float(lam), rule, float(omega),
                         weights, mode, feature_mask, _mask(fixed, n, "fixed"), int(threads or 0), progress)
    return result.astype(array.dtype, copy=False)


_SIZE = re.compile(r"^([0-9]+(?:\.[0-9]+)?)\s*([KMGT]?)(i?B?)$", re.IGNORECASE)


def parse_size(size):
    """Bytes of 512M, 1G, 1GiB (powers of 1024) or 1GB (powers of 1000); an int is bytes."""
    if isinstance(size, int):
        return size
    match = _SIZE.match(str(size).strip())
    if not match:
        raise ValueError("memory_budget: '%s' is not a size such as 512M, 1G, 1GB or 1GiB" % size)
    value, unit, suffix = match.groups()
    base = 1000 if suffix.upper() == "B" and unit else 1024
    return int(float(value) * base ** " KMGT".index(unit.upper() or " "))


def smooth_file(inp, out, **options):
    """Smooths file ``inp`` into ``out`` as ``gls smooth`` does (PLY, OBJ, OFF or STL; PLY out
    of core when it does not fit the memory budget) and returns the run's report as a dict.

    Options: lam (a number, "auto" (the default) or "sure"), omega, weights, features ("none", "auto", "pinned-auto", an index FILE or
    "prop:NAME"), fixed (index FILE), confidence (PLY property), memory_budget (bytes or
    "512M"), mode ("auto", "in-core", "out-of-core"), tmp, patch_vertices, halo_rings, threads,
    ascii, progress.
    """
    if "memory_budget" in options:
        options["memory_budget"] = parse_size(options["memory_budget"])
    return json.loads(_gls.smooth_file(str(inp), str(out), options))


def detect_features(vertices, faces, kind="auto"):
    """Sharp creases ("auto": a (k, 2) array of the crease sides' vertex pairs) or the paper's
    point features ("pinned-auto": a boolean mask, one value per vertex)."""
    array = _positions(vertices)
    offsets, indices = _faces(faces, array.shape[0])
    return _gls.detect_features(np.ascontiguousarray(array, dtype=np.float64), offsets, indices, kind)


def read_ply(path):
    """Reads a PLY file: a dict with "vertices" ((n, 3) float64), "faces" ((m, k) int64 array
    when every face has k corners, else a list of arrays) and "properties" (every other scalar
    vertex property by name, as float64 arrays)."""
    vertices, offsets, indices, properties = _gls.read_ply(str(path))
    sizes = np.diff(offsets)
    if len(sizes) and np.all(sizes == sizes[0]):
        faces = indices.astype(np.int64).reshape(-1, int(sizes[0]))
    else:
        faces = [indices[offsets[i]:offsets[i + 1]].astype(np.int64) for i in range(len(sizes))]
    return {"vertices": vertices, "faces": faces, "properties": dict(properties)}


def write_ply(path, vertices, faces, properties=None, ascii=False):
    """Writes a PLY file of ``vertices`` ((n, 3), written as float32 if float32, else
    float64), ``faces`` (as for smooth) and ``properties`` (name -> (n,) array, written in the
    array's type among int8..uint32, float32, float64)."""
    array = _positions(vertices)
    array = array.astype("<f4" if array.dtype == np.float32 else "<f8", copy=False)
    n = array.shape[0]
    offsets, indices = _faces(faces, n)
    names = {np.dtype(np.int8): "char", np.dtype(np.uint8): "uchar", np.dtype(np.int16): "short",
             np.dtype(np.uint16): "ushort", np.dtype(np.int32): "int", np.dtype(np.uint32): "uint",
             np.dtype(np.float32): "float", np.dtype(np.float64): "double"}
    columns = [("x", array[:, 0]), ("y", array[:, 1]), ("z", array[:, 2])]
    for name, values in (properties or {}).items():
        if not re.fullmatch(r"[^\s]+", str(name)) or name in ("x", "y", "z"):
            raise ValueError("properties: '%s' is not a property name (no spaces, not x, y or z)" % name)
        values = np.asarray(values)
        values = values.astype(values.dtype.newbyteorder("="), copy=False)
        if values.shape != (n,):
            raise ValueError("properties: '%s' needs one value per vertex (%d), got shape %s" % (name, n, values.shape))
        if values.dtype not in names:
            values = values.astype(np.float64)
        columns.append((name, values))
    vertex_type = np.dtype([(name, values.dtype) for name, values in columns])
    records = np.empty(n, dtype=vertex_type.newbyteorder("<"))
    for name, values in columns:
        records[name] = values
    header = ["ply", "format %s 1.0" % ("ascii" if ascii else "binary_little_endian"), "element vertex %d" % n]
    header += ["property %s %s" % (names[np.dtype(values.dtype)], name) for name, values in columns]
    header += ["element face %d" % (len(offsets) - 1), "property list uchar uint vertex_indices", "end_header"]
    sizes = np.diff(offsets)
    if len(sizes) and sizes.max() > 255:
        raise ValueError("faces: a face has more than 255 corners")
    # Written beside `path` and renamed over it at the end, as gls writes its outputs.
    directory = os.path.dirname(os.path.abspath(path))
    handle, temporary = tempfile.mkstemp(prefix=os.path.basename(path) + ".tmp-", dir=directory)
    try:
        # The mode of the file replaced, or what a new file would get (mkstemp makes it 0600).
        umask = os.umask(0)
        os.umask(umask)
        mode = os.stat(path).st_mode & 0o7777 if os.path.exists(path) else 0o666 & ~umask
        os.fchmod(handle, mode)
        with os.fdopen(handle, "wb") as out:
            out.write(("\n".join(header) + "\n").encode())
            if ascii:
                for i in range(n):
                    out.write((" ".join(repr(records[i][k].item()) for k in range(len(columns))) + "\n").encode())
                for f in range(len(sizes)):
                    corners = indices[offsets[f]:offsets[f + 1]]
                    out.write(("%d %s\n" % (len(corners), " ".join(str(c) for c in corners))).encode())
            elif len(sizes) and np.all(sizes == sizes[0]):
                k = int(sizes[0])
                face_records = np.empty(len(sizes), dtype=np.dtype([("k", "u1"), ("v", "<u4", (k,))]))
                face_records["k"] = k
                face_records["v"] = indices.reshape(-1, k)
                out.write(records.tobytes())
                out.write(face_records.tobytes())
            else:
                out.write(records.tobytes())
                for f in range(len(sizes)):
                    out.write(np.uint8(sizes[f]).tobytes())
                    out.write(indices[offsets[f]:offsets[f + 1]].astype("<u4").tobytes())
        os.replace(temporary, path)
    except BaseException:
        os.unlink(temporary)
        raise
