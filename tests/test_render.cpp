// gls render: one camera for every panel, noise that shows and smoothing that removes it, colours
// that need what they colour by. (tests/python checks the PNG with Open3D's decoder.)
#include <cmath>
#include <cstring>

#include "cli_fixture.h"

namespace {

// The PNG gls writes (8-bit RGB, stored deflate blocks), decoded.
struct Picture {
    int width = 0, height = 0;
    std::vector<std::uint8_t> rgb;
    int grey(int x, int y) const {
        const std::uint8_t* p = &rgb[3 * (std::size_t(y) * std::size_t(width) + std::size_t(x))];
        return (p[0] + p[1] + p[2]) / 3;
    }
};

std::uint32_t big_endian(const std::string& bytes, std::size_t at) {
    return std::uint32_t(std::uint8_t(bytes[at])) << 24 | std::uint32_t(std::uint8_t(bytes[at + 1])) << 16 |
           std::uint32_t(std::uint8_t(bytes[at + 2])) << 8 | std::uint32_t(std::uint8_t(bytes[at + 3]));
}

Picture decode(const std::string& png) {
    Picture picture;
    EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
    std::string zlib;
    for (std::size_t at = 8; at + 8 <= png.size();) {
        const std::uint32_t size = big_endian(png, at);
        const std::string type = png.substr(at + 4, 4);
        if (type == "IHDR") {
            picture.width = static_cast<int>(big_endian(png, at + 8));
            picture.height = static_cast<int>(big_endian(png, at + 12));
        }
        if (type == "IDAT") zlib += png.substr(at + 8, size);
        at += 12 + size;
    }
    std::string raw;
    for (std::size_t at = 2; at < zlib.size();) {
        const bool last = zlib[at] & 1;
        const std::size_t length = std::uint8_t(zlib[at + 1]) | std::size_t(std::uint8_t(zlib[at + 2])) << 8;
        raw += zlib.substr(at + 5, length);
        at += 5 + length;
        if (last) break;
    }
    const std::size_t row = 3 * std::size_t(picture.width) + 1;
    EXPECT_EQ(raw.size(), row * std::size_t(picture.height));
    for (int y = 0; y < picture.height; ++y)
        picture.rgb.insert(picture.rgb.end(), raw.begin() + static_cast<std::ptrdiff_t>(row * std::size_t(y) + 1),
                           raw.begin() + static_cast<std::ptrdiff_t>(row * std::size_t(y + 1)));
    return picture;
}

// Mean |Laplacian| of the grey levels over pixels whose 4 neighbours are all on the mesh, in
// the panel [x0, x0 + width): how rough the drawn surface looks.
double roughness(const Picture& p, int x0, int width) {
    double sum = 0;
    std::uint64_t count = 0;
    for (int y = 1; y + 1 < p.height; ++y)
        for (int x = x0 + 1; x + 1 < x0 + width; ++x) {
            const int c = p.grey(x, y), l = p.grey(x - 1, y), r = p.grey(x + 1, y), u = p.grey(x, y - 1),
                      d = p.grey(x, y + 1);
            if (c == 255 || l == 255 || r == 255 || u == 255 || d == 255) continue;
            sum += std::abs(4 * c - l - r - u - d);
            ++count;
        }
    return count ? sum / double(count) : 0.0;
}

class Render : public Cli {};

TEST_F(Render, EveryPanelHasTheSameCameraAndNoiseShows) {
    ASSERT_EQ(cli("synth torus --vertices 20000 --noise 0.3 --out " + path("noisy.ply")).code, 0);
    ASSERT_EQ(cli("smooth " + path("noisy.ply") + " " + path("smooth.ply") + " -q").code, 0);
    const Outcome same =
        cli("render " + path("noisy.ply") + " " + path("noisy.ply") + " --size 160x120 --out " + path("same.png"));
    ASSERT_EQ(same.code, 0) << same.err;
    EXPECT_NE(same.err.find("2 panels"), std::string::npos) << same.err;
    const Picture twins = decode(read(path("same.png")));
    ASSERT_EQ(twins.width, 320);
    ASSERT_EQ(twins.height, 120);
    std::uint64_t drawn = 0;
    for (int y = 0; y < twins.height; ++y)
        for (int x = 0; x < 160; ++x) {
            ASSERT_EQ(twins.grey(x, y), twins.grey(x + 160, y)) << x << " " << y;
            drawn += twins.grey(x, y) != 255;
        }
    EXPECT_GT(drawn, 160u * 120u / 5) << "the torus fills the frame";
    EXPECT_EQ(twins.grey(0, 0), 255) << "white background";

    ASSERT_EQ(cli("render " + path("noisy.ply") + " " + path("smooth.ply") + " --view top --size 200x200 --out " +
                  path("before_after.png"))
                  .code,
              0);
    const Picture before_after = decode(read(path("before_after.png")));
    const double noisy = roughness(before_after, 0, 200), smoothed = roughness(before_after, 200, 200);
    EXPECT_GT(noisy, 3 * smoothed) << noisy << " vs " << smoothed;
}

TEST_F(Render, ColoursNeedWhatTheyColourBy) {
    ASSERT_EQ(cli("synth sphere --vertices 2000 --noise 0.2 --out " + path("a.ply")).code, 0);
    ASSERT_EQ(cli("synth sphere --vertices 3000 --noise 0.2 --out " + path("b.ply")).code, 0);
    Outcome run =
        cli("render " + path("a.ply") + " " + path("b.ply") + " --colour displacement --out " + path("d.png"));
    EXPECT_EQ(run.code, 1);
    EXPECT_NE(run.err.find("needs the vertices of"), std::string::npos) << run.err;
    EXPECT_FALSE(fs::exists(path("d.png")));
    run = cli("render " + path("a.ply") + " --colour quality --out " + path("q.png"));
    EXPECT_EQ(run.code, 1);
    EXPECT_NE(run.err.find("quality"), std::string::npos) << run.err;
    run = cli("render " + path("a.ply") + " --view 10,100 --out " + path("v.png"));
    EXPECT_EQ(run.code, 2);
    ASSERT_EQ(cli("smooth " + path("a.ply") + " " + path("s.ply") + " -q").code, 0);
    run = cli("render " + path("a.ply") + " " + path("s.ply") + " --colour displacement --out " + path("d.png"));
    ASSERT_EQ(run.code, 0) << run.err;
    EXPECT_NE(run.err.find("colour bar to"), std::string::npos) << run.err;
    const Picture picture = decode(read(path("d.png")));
    // The second panel is coloured (viridis has no grey), the first is grey.
    std::uint64_t coloured = 0, grey_left = 0, drawn_left = 0;
    for (int y = 0; y < picture.height; ++y)
        for (int x = 0; x < picture.width; ++x) {
            const std::uint8_t* p = &picture.rgb[3 * (std::size_t(y) * std::size_t(picture.width) + std::size_t(x))];
            const bool grey = p[0] == p[1] && p[1] == p[2];
            if (x < picture.width / 2 && p[0] != 255) {
                ++drawn_left;
                grey_left += grey;
            }
            coloured += x >= picture.width / 2 && !grey;
        }
    EXPECT_EQ(grey_left, drawn_left);
    EXPECT_GT(coloured, 1000u);
}

}  // namespace
