// gls stream, noise: the scan's noise estimate without loading a patch. The read pass lists
// the corners of the faces around each sampled vertex (the fits' first ring); the route pass,
// which reads the faces again, keeps the faces around those corners; the fits then run on that
// small mesh, numbered in vertex order, and give the bits of estimate_noise() in core.
#include <algorithm>

#include "detail/passes.h"
#include "detail/spill.h"

namespace gls::stream_detail {

NoiseSampler::RankedVertices::RankedVertices(std::uint64_t vertices, const std::vector<std::uint32_t>& kept)
    : words((vertices + 63) / 64, 0), before(words.size()) {
    for (std::size_t at = 0; at < kept.size(); at += 1 + std::size_t{kept[at]})
        for (std::uint32_t c = 1; c <= kept[at]; ++c)
            words[kept[at + c] >> 6] |= std::uint64_t{1} << (kept[at + c] & 63);
    for (std::size_t word = 0; word < words.size(); ++word) {
        before[word] = size;
        size += static_cast<std::uint32_t>(__builtin_popcountll(words[word]));
    }
}

NoiseSampler::NoiseSampler(std::uint64_t vertices)
    : vertices_(vertices), multiplier_(~std::uint64_t{0} / noise_sample_stride(vertices) + 1) {}

void NoiseSampler::read_face(const std::uint32_t* corners, std::uint32_t count) {
    if (std::none_of(corners, corners + count, [this](std::uint32_t v) { return sampled(v); })) return;
    first_ring_records_.push_back(count);
    first_ring_records_.insert(first_ring_records_.end(), corners, corners + count);
}

void NoiseSampler::end_of_read() {
    first_ring_ = RankedVertices(vertices_, first_ring_records_);
    first_ring_records_ = {};
    first_ring_faces_.assign(first_ring_.size, 0);
}

void NoiseSampler::route_face(const std::uint32_t* corners, std::uint32_t count) {
    bool keep = false;
    for (std::uint32_t c = 0; c < count; ++c) {
        const std::uint32_t v = corners[c];
        if (!first_ring_.has(v)) continue;
        if (sampled(v)) {
            keep = true;  // a sample's own faces, all of them
            continue;
        }
        // Past noise_crossed_faces a corner is not crossed: one face more tells the fits so.
        std::uint32_t& faces = first_ring_faces_[first_ring_.rank(v)];
        if (faces <= noise_crossed_faces) {
            ++faces;
            keep = true;
        }
    }
    if (!keep) return;
    kept_.push_back(count);
    kept_.insert(kept_.end(), corners, corners + count);
}

std::vector<std::pair<std::uint32_t, double>> NoiseSampler::residuals(const std::string& positions) const {
    // The small mesh: the kept faces over their corners, numbered in vertex order.
    const RankedVertices corners(vertices_, kept_);
    std::vector<std::uint32_t> ids;
    ids.reserve(corners.size);
    for (std::size_t word = 0; word < corners.words.size(); ++word)
        for (std::uint64_t bits = corners.words[word]; bits; bits &= bits - 1)
            ids.push_back(static_cast<std::uint32_t>(64 * word + static_cast<std::uint64_t>(__builtin_ctzll(bits))));
    Mesh mesh;
    mesh.positions.resize(3 * ids.size());
    if (!ids.empty()) {
        // The corners are read in ascending order, each block once: a few blocks suffice (the
        // budget's eighth, a 480 MB cache at 20M vertices, took 0.5-0.7 s to touch).
        PositionCache cache(positions, vertices_, 1u << 20);
        for (std::size_t i = 0; i < ids.size(); ++i) std::copy_n(cache.get(ids[i]), 3, &mesh.positions[3 * i]);
    }
    mesh.face_offsets.push_back(0);
    for (std::size_t at = 0; at < kept_.size(); at += 1 + std::size_t{kept_[at]}) {
        for (std::uint32_t c = 1; c <= kept_[at]; ++c) mesh.face_indices.push_back(corners.rank(kept_[at + c]));
        mesh.face_offsets.push_back(mesh.face_indices.size());
    }
    std::vector<std::uint8_t> sample(ids.size(), 0);
    std::vector<std::uint32_t> samples;
    for (std::uint32_t i = 0; i < ids.size(); ++i)
        if (sampled(ids[i])) {
            sample[i] = 1;
            samples.push_back(i);
        }
    const VertexFaces incidence = noise_incidence(mesh, sample);
    std::vector<std::pair<std::uint32_t, double>> residuals(samples.size());
#pragma omp parallel for schedule(dynamic, 64)
    for (std::int64_t k = 0; k < static_cast<std::int64_t>(samples.size()); ++k) {
        const std::uint32_t i = samples[static_cast<std::size_t>(k)];
        residuals[static_cast<std::size_t>(k)] = {ids[i], noise_residual(mesh, incidence, i)};
    }
    return residuals;
}

NoiseEstimate NoiseSampler::estimate(const std::string& positions, const SideLengths& sides) const {
    // A sample without faces gives NaN in core, which noise_from_residuals() skips.
    std::vector<double> values;
    for (const auto& sample : residuals(positions)) values.push_back(sample.second);
    NoiseEstimate estimate;
    estimate.sigma = noise_from_residuals(std::move(values));
    estimate.h = sides.denoised_mean(estimate.sigma);
    return estimate;
}

}  // namespace gls::stream_detail
