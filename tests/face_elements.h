// PLY files whose faces are triangle strips or a range grid, written by the tests, with the
// same surface as a plain face list where one exists.
#pragma once

#include <cstdint>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace face_elements {

/// A noisy height field of `columns` x `rows` vertices at z about `depth`, vertex (r, c) at
/// index r * columns + c.
inline std::string vertex_lines(int columns, int rows, double depth, unsigned seed = 3) {
    std::mt19937 random(seed);
    std::normal_distribution<double> noise(0.0, 0.05);
    std::ostringstream out;
    out.precision(9);
    for (int r = 0; r < rows; ++r)
        for (int c = 0; c < columns; ++c) out << c << ' ' << r << ' ' << depth + noise(random) << '\n';
    return out.str();
}

inline std::string header(const std::string& format, int vertices, const std::string& faces) {
    return "ply\nformat " + format + " 1.0\nelement vertex " + std::to_string(vertices) +
           "\nproperty float x\nproperty float y\nproperty float z\n" + faces + "end_header\n";
}

/// The grid as one strip per row pair, as Cyberware files store it: v(r, 0), v(r + 1, 0),
/// v(r, 1), v(r + 1, 1), ...; rows after the first two in one record, joined by -1.
inline std::string strips_file(int columns, int rows) {
    std::vector<std::vector<int>> records(2);
    for (int r = 0; r + 1 < rows; ++r) {
        auto& record = records[r < 1 ? 0 : 1];
        if (!record.empty()) record.push_back(-1);
        for (int c = 0; c < columns; ++c) {
            record.push_back(r * columns + c);
            record.push_back((r + 1) * columns + c);
        }
    }
    std::string body = vertex_lines(columns, rows, 0);
    for (const auto& record : records) {
        body += std::to_string(record.size());
        for (int v : record) body += ' ' + std::to_string(v);
        body += '\n';
    }
    return header("ascii", columns * rows, "element tristrips 2\nproperty list int int vertex_indices\n") + body;
}

/// The same surface as strips_file(), as a face list with the strips' winding.
inline std::string faces_file(int columns, int rows) {
    std::string body = vertex_lines(columns, rows, 0);
    int faces = 0;
    for (int r = 0; r + 1 < rows; ++r)
        for (int c = 0; c + 1 < columns; ++c) {
            const int a = r * columns + c, b = (r + 1) * columns + c, d = a + 1, e = b + 1;
            body += "3 " + std::to_string(a) + ' ' + std::to_string(b) + ' ' + std::to_string(d) + '\n';
            body += "3 " + std::to_string(d) + ' ' + std::to_string(b) + ' ' + std::to_string(e) + '\n';
            faces += 2;
        }
    return header("ascii", columns * rows,
                  "element face " + std::to_string(faces) + "\nproperty list uchar int vertex_indices\n") +
           body;
}

/// A range grid of `columns` x `rows` cells at depth `depth`, every cell holding its vertex
/// except those in `missing` (cell indices), whose vertices are still listed but unused.
inline std::string range_grid_file(int columns, int rows, double depth, const std::vector<int>& missing,
                                   const std::string& vertices_override = "") {
    std::string body = vertices_override.empty() ? vertex_lines(columns, rows, depth) : vertices_override;
    for (int cell = 0; cell < columns * rows; ++cell) {
        bool gone = false;
        for (int m : missing) gone = gone || m == cell;
        body += gone ? std::string("0\n") : "1 " + std::to_string(cell) + '\n';
    }
    return "ply\nformat ascii 1.0\nobj_info num_cols " + std::to_string(columns) + "\nobj_info num_rows " +
           std::to_string(rows) + "\nelement vertex " + std::to_string(columns * rows) +
           "\nproperty float x\nproperty float y\nproperty float z\nelement range_grid " +
           std::to_string(columns * rows) + "\nproperty list uchar int vertex_indices\nend_header\n" + body;
}

}  // namespace face_elements
