// Noise estimate from local quadric fits: the residual of each sampled vertex from a height
// field fitted to its 2-ring in the frame of the ring's PCA plane (the vertex left out), as in
// moving-least-squares surface fitting (Levin 1998; Alexa et al. 2003), scaled by the fit's
// own prediction variance and summarised by the median absolute deviation (Hampel 1974).
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

#include "gls.h"

namespace gls {

std::uint64_t noise_sample_stride(std::uint64_t vertices) {
    return std::max<std::uint64_t>(1, vertices / noise_samples);
}

namespace {

// The corners of the faces around each of `vertices`, appended to `out`; with `crossing`, only
// around those of at most noise_crossed_faces faces.
void face_neighbours(const Mesh& mesh, const VertexFaces& incidence, const std::vector<std::uint32_t>& vertices,
                     std::vector<std::uint32_t>& out, bool crossing) {
    for (std::uint32_t u : vertices) {
        if (crossing && incidence.offsets[u + 1] - incidence.offsets[u] > noise_crossed_faces) continue;
        for (std::uint64_t k = incidence.offsets[u]; k < incidence.offsets[u + 1]; ++k) {
            const std::uint32_t f = incidence.faces[k];
            out.insert(out.end(), mesh.face_indices.begin() + static_cast<std::ptrdiff_t>(mesh.face_offsets[f]),
                       mesh.face_indices.begin() + static_cast<std::ptrdiff_t>(mesh.face_offsets[f + 1]));
        }
    }
}

void sort_unique(std::vector<std::uint32_t>& list) {
    std::sort(list.begin(), list.end());
    list.erase(std::unique(list.begin(), list.end()), list.end());
}

}  // namespace

double noise_residual(const Mesh& mesh, const VertexFaces& incidence, std::uint32_t v) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    // Two steps across faces from v, without v, ascending (so any numbering in the same order
    // gives the same sums).
    std::vector<std::uint32_t> first, ring;
    face_neighbours(mesh, incidence, {v}, first, false);
    sort_unique(first);
    face_neighbours(mesh, incidence, first, ring, true);
    sort_unique(ring);
    ring.erase(std::remove(ring.begin(), ring.end(), v), ring.end());
    if (ring.size() < 10) return nan;
    auto point = [&](std::uint32_t u) { return Eigen::Vector3d(mesh.positions.data() + 3 * std::uint64_t{u}); };
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    for (std::uint32_t u : ring) centre += point(u);
    centre /= static_cast<double>(ring.size());
    Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
    for (std::uint32_t u : ring) {
        const Eigen::Vector3d d = point(u) - centre;
        covariance += d * d.transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> frame(covariance);
    if (frame.info() != Eigen::Success) return nan;
    const Eigen::Matrix3d axes = frame.eigenvectors();  // column 0: the normal (smallest eigenvalue)
    // Coordinates in units of the ring's size, so that the fit is well conditioned at any scale.
    const double size = std::sqrt(covariance.trace() / static_cast<double>(ring.size()));
    if (!(size > 0)) return nan;
    // Height z = a x^2 + b xy + c y^2 + d x + e y + f over the plane, by least squares.
    auto basis = [](const Eigen::Vector3d& local) {
        Eigen::Matrix<double, 6, 1> row;
        row << local[1] * local[1], local[1] * local[2], local[2] * local[2], local[1], local[2], 1.0;
        return row;
    };
    Eigen::Matrix<double, 6, 6> normal = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> rhs = Eigen::Matrix<double, 6, 1>::Zero();
    for (std::uint32_t u : ring) {
        const Eigen::Vector3d local = axes.transpose() * (point(u) - centre) / size;
        const Eigen::Matrix<double, 6, 1> row = basis(local);
        normal += row * row.transpose();
        rhs += row * local[0];
    }
    const Eigen::LDLT<Eigen::Matrix<double, 6, 6>> fit(normal);
    if (fit.info() != Eigen::Success || !(fit.rcond() > 1e-12)) return nan;
    const Eigen::Matrix<double, 6, 1> coefficients = fit.solve(rhs);
    const Eigen::Vector3d local = axes.transpose() * (point(v) - centre) / size;
    const Eigen::Matrix<double, 6, 1> at = basis(local);
    // Var(fit at v) = sigma^2 at^T (A^T A)^-1 at; the residual's is sigma^2 (1 + that).
    const double q = at.dot(fit.solve(at));
    const double residual = size * (local[0] - at.dot(coefficients)) / std::sqrt(1.0 + q);
    return std::isfinite(residual) ? residual : nan;
}

double noise_from_residuals(std::vector<double> residuals) {
    std::vector<double> magnitudes;
    for (double r : residuals)
        if (!std::isnan(r)) magnitudes.push_back(std::abs(r));
    if (magnitudes.empty()) return 0.0;
    const std::size_t middle = magnitudes.size() / 2;
    std::nth_element(magnitudes.begin(), magnitudes.begin() + static_cast<std::ptrdiff_t>(middle), magnitudes.end());
    return 1.4826 * magnitudes[middle];
}

SideLengths face_side_lengths(const Mesh& mesh) {
    SideLengths sides;
    for (std::uint64_t f = 0; f < mesh.face_count(); ++f) {
        const std::uint64_t begin = mesh.face_offsets[f], end = mesh.face_offsets[f + 1];
        const double* previous = &mesh.positions[3 * std::uint64_t{mesh.face_indices[end - 1]}];
        for (std::uint64_t c = begin; c < end; ++c) {
            const double* p = &mesh.positions[3 * std::uint64_t{mesh.face_indices[c]}];
            sides.add(std::sqrt((p[0] - previous[0]) * (p[0] - previous[0]) +
                                (p[1] - previous[1]) * (p[1] - previous[1]) +
                                (p[2] - previous[2]) * (p[2] - previous[2])));
            previous = p;
        }
    }
    return sides;
}

double SideLengths::denoised_mean(double sigma) const {
    if (count == 0) return 0.0;
    const double mean = sum / static_cast<double>(count), mean_square = sum_squares / static_cast<double>(count);
    if (!(mean_square > 0)) return 0.0;
    // Noise across a side adds about 2 sigma^2 to its square (two independent offsets).
    return mean / std::sqrt(mean_square) * std::sqrt(std::max(0.0, mean_square - 2 * sigma * sigma));
}

VertexFaces noise_incidence(const Mesh& mesh, const std::vector<std::uint8_t>& sampled) {
    // A sample's faces and the faces of their corners: those lists alone, not every vertex's.
    std::vector<std::uint8_t> listed(mesh.vertex_count(), 0);
    const auto corners = mesh.face_indices.begin();
    for (std::uint64_t f = 0; f < mesh.face_count(); ++f) {
        const auto begin = corners + static_cast<std::ptrdiff_t>(mesh.face_offsets[f]);
        const auto end = corners + static_cast<std::ptrdiff_t>(mesh.face_offsets[f + 1]);
        if (std::any_of(begin, end, [&sampled](std::uint32_t v) { return sampled[v] != 0; }))
            std::for_each(begin, end, [&listed](std::uint32_t v) { listed[v] = 1; });
    }
    return vertex_faces(mesh, &listed);
}

NoiseEstimate estimate_noise(const Mesh& mesh) {
    const std::uint64_t n = mesh.vertex_count(), stride = noise_sample_stride(n);
    std::vector<std::uint8_t> sampled(n, 0);
    for (std::uint64_t v = 0; v < n; v += stride) sampled[v] = 1;
    const VertexFaces incidence = noise_incidence(mesh, sampled);
    std::vector<double> residuals((n + stride - 1) / stride);
#pragma omp parallel for schedule(dynamic, 64)
    for (std::int64_t k = 0; k < static_cast<std::int64_t>(residuals.size()); ++k)
        residuals[k] = noise_residual(mesh, incidence, static_cast<std::uint32_t>(k * stride));
    NoiseEstimate estimate;
    estimate.sigma = noise_from_residuals(std::move(residuals));
    estimate.h = face_side_lengths(mesh).denoised_mean(estimate.sigma);
    return estimate;
}

}  // namespace gls
