// gls._gls: the library for Python (pybind11), as thin as it can be. python/gls/__init__.py
// turns NumPy arrays, polygon lists and Open3D meshes into these calls' plain arrays.
#include <omp.h>
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstring>
#include <memory>
#include <optional>

#include "io/ply.h"
#include "run/run.h"
#include "solve/gls.h"

namespace py = pybind11;

namespace {

using Doubles = py::array_t<double, py::array::c_style | py::array::forcecast>;
using Offsets = py::array_t<std::uint64_t, py::array::c_style | py::array::forcecast>;
using Indices = py::array_t<std::uint32_t, py::array::c_style | py::array::forcecast>;
using Mask = py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast>;

gls::Mesh mesh_of(const Doubles& vertices, const Offsets& offsets, const Indices& indices) {
    gls::Mesh mesh;
    mesh.positions.assign(vertices.data(), vertices.data() + vertices.size());
    mesh.face_offsets.assign(offsets.data(), offsets.data() + offsets.size());
    mesh.face_indices.assign(indices.data(), indices.data() + indices.size());
    const std::uint64_t n = mesh.vertex_count();
    for (std::uint32_t v : mesh.face_indices)
        if (v >= n)
            throw gls::InputError("face index " + std::to_string(v) + " is out of range (" + std::to_string(n) +
                                  " vertices)");
    return mesh;
}

std::vector<std::uint8_t> mask_of(const py::object& mask) {
    if (mask.is_none()) return {};
    const Mask m = mask.cast<Mask>();
    return std::vector<std::uint8_t>(m.data(), m.data() + m.size());
}

py::array_t<double> positions_array(const std::vector<double>& positions) {
    py::array_t<double> out({static_cast<py::ssize_t>(positions.size() / 3), py::ssize_t{3}});
    std::memcpy(out.mutable_data(), positions.data(), positions.size() * sizeof(double));
    return out;
}

// Runs `work` without the GIL and with `threads` OpenMP threads (0: as it was).
template <typename Work>
auto released(int threads, Work&& work) {
    const int before = omp_get_max_threads();
    if (threads > 0) omp_set_num_threads(threads);
    struct Restore {
        int threads;
        ~Restore() { omp_set_num_threads(threads); }
    } restore{before};
    py::gil_scoped_release release;
    return work();
}

// A Python progress callback as the library's, called with the GIL held. The library copies
// its callbacks without the GIL, so the copies share one reference, released under the GIL. An
// exception the callback raises cannot pass through the solver's threads: it is kept, the
// callback is not called again, and it is raised when the run is over (rethrow()).
struct Callback {
    py::object function;
    std::optional<py::error_already_set> error;
};
using SharedCallback = std::shared_ptr<Callback>;

SharedCallback share(const py::object& function) {
    if (function.is_none()) return {};
    return SharedCallback(new Callback{function, {}}, [](Callback* callback) {
        py::gil_scoped_acquire acquire;
        delete callback;
    });
}

std::function<void(const char*, double)> progress_of(const SharedCallback& callback) {
    if (!callback) return {};
    return [callback](const char* stage, double done) {
        py::gil_scoped_acquire acquire;
        if (callback->error) return;
        try {
            callback->function(stage, done);
        } catch (py::error_already_set& error) {
            callback->error = std::move(error);
        }
    };
}

void rethrow(const SharedCallback& callback) {
    if (callback && callback->error) throw std::move(*callback->error);
}

py::array_t<double> smooth(const Doubles& vertices, const Offsets& offsets, const Indices& indices, double lam,
                           const std::string& lam_rule, double omega, const std::string& weights,
                           const std::string& features, const py::object& feature_mask, const py::object& fixed_mask,
                           int threads, const py::object& progress) {
    const gls::Mesh mesh = mesh_of(vertices, offsets, indices);
    gls::Constraints constraints;
    constraints.feature = mask_of(feature_mask);
    constraints.fixed = mask_of(fixed_mask);
    gls::SmoothOptions options;
    options.barycenter_weight = lam;
    options.feature_weight = omega;
    options.weights = gls::weights_from_name(weights);
    options.smooth_creases = features == "auto";
    const SharedCallback callback = share(progress);
    options.progress = progress_of(callback);
    const std::vector<double> positions = released(threads, [&] {
        if (features == "pinned-auto") constraints.feature = gls::detect_features(mesh);
        if (lam_rule == "sure")
            options.barycenter_weight =
                gls::choose_barycenter_weight(mesh, gls::estimate_noise(mesh), options.weights).lambda;
        if (lam_rule == "auto")
            options.barycenter_weight = gls::barycenter_weight_for_noise(gls::estimate_noise(mesh).sigma_h(),
                                                                         gls::thin_faces(mesh), mesh.face_count());
        return gls::smooth(mesh, constraints, options).positions;
    });
    rethrow(callback);
    return positions_array(positions);
}

py::object detect_features(const Doubles& vertices, const Offsets& offsets, const Indices& indices,
                           const std::string& kind) {
    const gls::Mesh mesh = mesh_of(vertices, offsets, indices);
    if (kind == "pinned-auto") {
        const std::vector<std::uint8_t> mask = released(0, [&] { return gls::detect_features(mesh); });
        py::array_t<bool> out(static_cast<py::ssize_t>(mask.size()));
        for (std::size_t v = 0; v < mask.size(); ++v) out.mutable_data()[v] = mask[v] != 0;
        return std::move(out);
    }
    if (kind != "auto") throw gls::InputError("features: '" + kind + "' is not auto or pinned-auto");
    const gls::Creases creases = released(0, [&] { return gls::find_creases(mesh, gls::CreaseOptions{}); });
    py::array_t<std::uint32_t> out({static_cast<py::ssize_t>(creases.side_count()), py::ssize_t{2}});
    std::memcpy(out.mutable_data(), creases.sides.data(), creases.sides.size() * sizeof(std::uint32_t));
    return std::move(out);
}

std::string smooth_file(const std::string& input, const std::string& output, const py::dict& given) {
    gls::RunOptions options;
    gls::SmoothOptions& smoothing = options.patches.smooth;
    int threads = 0;
    SharedCallback callback;
    for (const auto& [key_object, value] : given) {
        const std::string key = key_object.cast<std::string>();
        if (key == "lam" && py::isinstance<py::str>(value)) {
            const std::string rule = value.cast<std::string>();
            if (rule != "auto" && rule != "sure")
                throw gls::InputError("lam: '" + rule + "' is not a number, auto or sure");
            options.lambda_rule = rule == "auto" ? gls::LambdaRule::noise : gls::LambdaRule::risk;
        } else if (key == "lam") {
            smoothing.barycenter_weight = value.cast<double>();
            options.lambda_rule = gls::LambdaRule::given;
        } else if (key == "omega") smoothing.feature_weight = value.cast<double>();
        else if (key == "weights") smoothing.weights = gls::weights_from_name(value.cast<std::string>());
        else if (key == "features") options.features = value.cast<std::string>();
        else if (key == "fixed") options.fixed_file = value.cast<std::string>();
        else if (key == "confidence") options.confidence = value.cast<std::string>();
        else if (key == "memory_budget") options.memory_budget = value.cast<std::uint64_t>();
        else if (key == "mode") {
            const std::string mode = value.cast<std::string>();
            if (mode == "auto") options.mode = gls::RunMode::automatic;
            else if (mode == "in-core") options.mode = gls::RunMode::in_core;
            else if (mode == "out-of-core") options.mode = gls::RunMode::out_of_core;
            else throw gls::InputError("mode: '" + mode + "' is not auto, in-core or out-of-core");
        } else if (key == "tmp") options.work_directory = value.cast<std::string>();
        else if (key == "patch_vertices") options.patches.patch_vertices = value.cast<std::uint64_t>();
        else if (key == "halo_rings") options.patches.halo_rings = value.cast<int>();
        else if (key == "threads") threads = value.cast<int>();
        else if (key == "ascii")
            options.output_format = value.cast<bool>() ? static_cast<int>(gls::PlyFormat::ascii) : -1;
        else if (key == "progress") {
            callback = share(py::reinterpret_borrow<py::object>(value));
            options.progress = progress_of(callback);
        } else throw gls::InputError("smooth_file: unknown option '" + key + "'");
    }
    const gls::RunReport report = released(threads, [&] { return gls::smooth_file(input, output, options); });
    rethrow(callback);
    return gls::report_json(report);
}

py::tuple read_ply(const std::string& path) {
    const gls::PlyFile ply = released(0, [&] { return gls::read_ply(path); });
    const gls::Mesh mesh = gls::extract_mesh(ply, path);
    py::dict properties;
    const auto vertex = ply.find("vertex");
    for (const gls::PlyProperty& property : ply.elements[static_cast<std::size_t>(vertex)].properties) {
        if (property.is_list || property.name == "x" || property.name == "y" || property.name == "z") continue;
        const std::vector<double> values = gls::vertex_property(ply, property.name, path);
        properties[py::str(property.name)] =
            py::array_t<double>(static_cast<py::ssize_t>(values.size()), values.data());
    }
    py::array_t<std::uint64_t> offsets(static_cast<py::ssize_t>(mesh.face_offsets.size()), mesh.face_offsets.data());
    py::array_t<std::uint32_t> indices(static_cast<py::ssize_t>(mesh.face_indices.size()), mesh.face_indices.data());
    return py::make_tuple(positions_array(mesh.positions), offsets, indices, properties);
}

}  // namespace

PYBIND11_MODULE(_gls, m) {
    m.doc() = "Global Laplacian Smoothing (Ji, Liu, Wang 2005) of triangle-mesh scans: the C++ core";
    py::register_exception_translator([](std::exception_ptr error) {
        try {
            if (error) std::rethrow_exception(error);
        } catch (const gls::InputError& e) {
            PyErr_SetString(PyExc_ValueError, e.what());
        } catch (const gls::IoError& e) {
            PyErr_SetString(PyExc_OSError, e.what());
        } catch (const gls::Error& e) {
            PyErr_SetString(PyExc_RuntimeError, e.what());
        }
    });
    m.def("smooth", &smooth, py::arg("vertices"), py::arg("offsets"), py::arg("indices"), py::arg("lam"),
          py::arg("lam_rule"), py::arg("omega"), py::arg("weights"), py::arg("features"), py::arg("feature_mask"),
          py::arg("fixed_mask"), py::arg("threads"), py::arg("progress"));
    m.def("detect_features", &detect_features, py::arg("vertices"), py::arg("offsets"), py::arg("indices"),
          py::arg("kind"));
    m.def("smooth_file", &smooth_file, py::arg("input"), py::arg("output"), py::arg("options"));
    m.def("read_ply", &read_ply, py::arg("path"));
    m.attr("version") = GLS_VERSION;
}
