"""The Python module: NumPy in, NumPy out, the CLI's result to the last bit, Open3D meshes,
the errors the CLI gives, progress, and PLY with every property."""
import os
import subprocess

import numpy as np
import pytest

import gls

GLS = os.environ.get("GLS_BINARY", "gls")


@pytest.fixture()
def noisy(tmp_path):
    path = tmp_path / "torus.ply"
    subprocess.run([GLS, "synth", "torus", "--vertices", "3000", "--noise", "0.3", "--out", str(path)],
                   check=True, capture_output=True)
    return path


def test_smooth_gives_the_cli_result_to_the_last_bit(noisy, tmp_path):
    mesh = gls.read_ply(noisy)
    subprocess.run([GLS, "smooth", str(noisy), str(tmp_path / "cli.ply"), "-q"], check=True)
    cli = gls.read_ply(tmp_path / "cli.ply")["vertices"]
    smoothed = gls.smooth(mesh["vertices"], mesh["faces"])
    assert smoothed.dtype == np.float64 and smoothed.shape == mesh["vertices"].shape
    # The file holds float32, as the input did: the same solve rounds to the same floats.
    assert np.array_equal(smoothed.astype(np.float32), cli.astype(np.float32))
    assert not np.array_equal(smoothed, mesh["vertices"])
    single = gls.smooth(mesh["vertices"].astype(np.float32), mesh["faces"], threads=1)
    assert single.dtype == np.float32
    assert np.array_equal(single, smoothed.astype(np.float32)), "one thread = all threads"


def test_lam_sure_and_auto_are_the_cli_choices(noisy, tmp_path):
    mesh = gls.read_ply(noisy)
    subprocess.run([GLS, "smooth", str(noisy), str(tmp_path / "cli.ply"), "-q", "--lambda", "sure"], check=True)
    cli = gls.read_ply(tmp_path / "cli.ply")["vertices"]
    smoothed = gls.smooth(mesh["vertices"], mesh["faces"], lam="sure")
    assert np.array_equal(smoothed.astype(np.float32), cli.astype(np.float32))
    assert not np.array_equal(smoothed, gls.smooth(mesh["vertices"], mesh["faces"]))
    report = gls.smooth_file(str(noisy), str(tmp_path / "file.ply"), lam="sure")
    assert report["lambda_rule"] == "sure" and 0.02 <= report["lambda"] <= 0.5
    report = gls.smooth_file(str(noisy), str(tmp_path / "file.ply"))
    assert report["lambda_rule"] == "auto" and report["options"]["lambda"] == "auto"
    assert np.array_equal(gls.smooth(mesh["vertices"], mesh["faces"], lam=report["lambda"]),
                          gls.smooth(mesh["vertices"], mesh["faces"])), "auto is the number it reports"
    with pytest.raises(ValueError):
        gls.smooth(mesh["vertices"], mesh["faces"], lam="best")


def test_polygon_lists_fixed_vertices_and_options(noisy):
    mesh = gls.read_ply(noisy)
    faces = [list(face) for face in mesh["faces"]]
    fixed = [0, 5, 17]
    smoothed = gls.smooth(mesh["vertices"], faces, fixed=fixed, lam=0.1, weights="cotangent")
    assert np.array_equal(smoothed[fixed], mesh["vertices"][fixed])
    assert np.abs(smoothed - mesh["vertices"]).max() > 0


def test_bad_input_raises_value_error_and_missing_files_os_error(tmp_path):
    vertices = np.zeros((3, 3))
    with pytest.raises(ValueError, match="indices must be in"):
        gls.smooth(vertices, np.array([[0, 1, 3]]))
    with pytest.raises(ValueError, match=r"\(n, 3\)"):
        gls.smooth(np.zeros((3, 2)), np.array([[0, 1, 2]]))
    with pytest.raises(ValueError, match="lambda"):
        gls.smooth(np.eye(3), np.array([[0, 1, 2]]), lam=-1)
    with pytest.raises(OSError, match="cannot open"):
        gls.smooth_file(tmp_path / "missing.ply", tmp_path / "out.ply")
    assert not (tmp_path / "out.ply").exists()
    with pytest.raises(ValueError, match="unknown option"):
        gls.smooth_file(tmp_path / "missing.ply", tmp_path / "out.ply", lamda=0.1)


def test_smooth_file_reports_like_the_cli_and_runs_out_of_core(noisy, tmp_path):
    report = gls.smooth_file(noisy, tmp_path / "a.ply")
    assert report["mode"] == "in-core" and report["vertices"] > 2900
    calls = []
    streamed = gls.smooth_file(noisy, tmp_path / "b.ply", mode="out-of-core", patch_vertices=1000,
                               memory_budget="256M", progress=lambda stage, done: calls.append((stage, done)))
    assert streamed["mode"] == "out-of-core" and streamed["patches"] >= 3
    a, b = gls.read_ply(tmp_path / "a.ply")["vertices"], gls.read_ply(tmp_path / "b.ply")["vertices"]
    assert np.abs(a - b).max() < 1e-3
    assert gls.parse_size("1GiB") == gls.parse_size("1G") == 1 << 30 and gls.parse_size("1GB") == 10 ** 9


def test_progress_is_called_during_a_long_solve(noisy):
    mesh = gls.read_ply(noisy)
    calls = []
    gls.smooth(mesh["vertices"], mesh["faces"], lam=0.01, progress=lambda stage, done: calls.append(done))
    assert calls and all(0 <= done <= 1 for done in calls)


def test_creases_are_found_on_a_cube(tmp_path):
    path = tmp_path / "cube.ply"
    subprocess.run([GLS, "synth", "cube", "--vertices", "6000", "--noise", "0.1", "--out", str(path)],
                   check=True, capture_output=True)
    mesh = gls.read_ply(path)
    sides = gls.detect_features(mesh["vertices"], mesh["faces"])
    assert sides.ndim == 2 and sides.shape[1] == 2 and len(sides) > 100
    smoothed = gls.smooth(mesh["vertices"], mesh["faces"], features="auto")
    assert smoothed.shape == mesh["vertices"].shape


def test_ply_round_trip_keeps_properties(tmp_path):
    vertices = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=np.float32)
    faces = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [2, 0, 3]])
    quality = np.array([0.5, 1, 2, 4])
    red = np.array([1, 2, 3, 250], dtype=np.uint8)
    for ascii in (False, True):
        gls.write_ply(tmp_path / "t.ply", vertices, faces, {"quality": quality, "red": red}, ascii=ascii)
        back = gls.read_ply(tmp_path / "t.ply")
        assert np.array_equal(back["vertices"], vertices) and np.array_equal(back["faces"], faces)
        assert np.array_equal(back["properties"]["quality"], quality)
        assert np.array_equal(back["properties"]["red"], red)
    report = gls.smooth_file(tmp_path / "t.ply", tmp_path / "s.ply")
    assert report["vertices"] == 4
    assert np.array_equal(gls.read_ply(tmp_path / "s.ply")["properties"]["red"], red), "the CLI keeps them"


def test_open3d_meshes_in_and_out(noisy):
    o3d = pytest.importorskip("open3d")
    mesh = gls.read_ply(noisy)
    o3d_mesh = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(mesh["vertices"]),
                                         o3d.utility.Vector3iVector(mesh["faces"]))
    o3d_mesh.compute_vertex_normals()
    smoothed = gls.smooth(o3d_mesh)
    assert isinstance(smoothed, o3d.geometry.TriangleMesh)
    assert np.array_equal(np.asarray(smoothed.vertices), gls.smooth(mesh["vertices"], mesh["faces"]))
    assert np.array_equal(np.asarray(smoothed.triangles), mesh["faces"])
    assert smoothed.has_vertex_normals()
    assert np.array_equal(np.asarray(o3d_mesh.vertices), mesh["vertices"]), "the input is left as it was"


def test_render_writes_a_png_other_decoders_read(noisy, tmp_path):
    o3d = pytest.importorskip("open3d")
    smoothed = tmp_path / "smooth.ply"
    gls.smooth_file(noisy, smoothed)
    picture = tmp_path / "before_after.png"
    subprocess.run([GLS, "render", str(noisy), str(smoothed), "--size", "120x90", "--colour", "displacement",
                    "--out", str(picture)], check=True, capture_output=True)
    pixels = np.asarray(o3d.io.read_image(str(picture)))
    assert pixels.shape == (90, 240, 3)
    assert (pixels != 255).any() and (pixels[0, 0] == 255).all()


def test_an_error_in_the_progress_callback_comes_back_after_the_run(noisy, tmp_path):
    mesh = gls.read_ply(noisy)
    calls = []

    def interrupted(stage, done):
        calls.append(done)
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        gls.smooth(mesh["vertices"], mesh["faces"], lam=0.01, progress=interrupted)
    assert len(calls) == 1, "not called again once it raised"
    with pytest.raises(KeyboardInterrupt):
        gls.smooth_file(noisy, tmp_path / "o.ply", mode="out-of-core", patch_vertices=1000, progress=interrupted)


def test_write_ply_gives_outputs_the_usual_mode_and_float_masks_mark_vertices(noisy, tmp_path):
    mesh = gls.read_ply(noisy)
    out = tmp_path / "w.ply"
    gls.write_ply(out, mesh["vertices"].astype(">f8"), mesh["faces"])
    umask = os.umask(0)
    os.umask(umask)
    assert os.stat(out).st_mode & 0o777 == 0o666 & ~umask
    with pytest.raises(ValueError, match="not a property name"):
        gls.write_ply(out, mesh["vertices"], mesh["faces"], {"bad name": np.zeros(len(mesh["vertices"]))})
    marks = np.zeros(len(mesh["vertices"]))
    marks[[3, 9]] = 1.0
    smoothed = gls.smooth(mesh["vertices"], mesh["faces"], fixed=marks)
    assert np.array_equal(smoothed[[3, 9]], mesh["vertices"][[3, 9]])
    assert not np.array_equal(smoothed[[0, 1]], mesh["vertices"][[0, 1]])
