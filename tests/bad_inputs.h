// The table of broken PLY files every reader test and the CLI test go through: each with the
// words its one-line error must contain.
#pragma once

#include <string>
#include <vector>

namespace bad_inputs {

struct Case {
    std::string name;  // a file name for it
    std::string bytes;
    std::string expected;  // part of the message
    bool reads = false;    // a valid file that `gls smooth` refuses (the reader accepts it)
};

inline std::string range_grid_header(const std::string& obj_info) {
    return "ply\nformat ascii 1.0\n" + obj_info +
           "element vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement range_grid 4\n"
           "property list uchar int vertex_indices\nend_header\n";
}

inline std::vector<Case> cases() {
    const std::string header3 =
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
        "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
    const std::string binary3 =
        "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
        "property float z\nend_header\n";
    return {
        {"empty.ply", "", "empty file"},
        {"stl.ply", "solid stl\nfacet normal 0 0 1\n", "not a PLY file"},
        {"no_end.ply", "ply\nformat ascii 1.0\nelement vertex 1\n", "no end_header"},
        {"format.ply", "ply\nformat foo 1.0\nend_header\n", "unknown format 'foo'"},
        {"type.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float16 x\nend_header\n",
         "unknown type 'float16'"},
        {"twice.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float x\nend_header\n",
         "declared twice"},
        {"overflow.ply", "ply\nformat ascii 1.0\nelement vertex 99999999999999999999999\nend_header\n",
         "overflows 64 bits"},
        {"no_z.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n0 0\n",
         "no 'z' property"},
        {"index_high.ply", header3 + "0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n", "refers to vertex 3"},
        {"index_negative.ply", header3 + "0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n", "refers to vertex -1"},
        {"list0.ply", header3 + "0 0 0\n1 0 0\n0 1 0\n0\n", "has 0 corners"},
        {"list1.ply", header3 + "0 0 0\n1 0 0\n0 1 0\n1 2\n", "has 1 corners"},
        {"list2.ply", header3 + "0 0 0\n1 0 0\n0 1 0\n2 0 1\n", "has 2 corners"},
        {"nan.ply", header3 + "0 0 0\nnan 0 0\n0 1 0\n3 0 1 2\n", "vertex 1 has a NaN coordinate"},
        {"inf.ply", header3 + "0 0 0\ninf 0 0\n0 1 0\n3 0 1 2\n", "infinite coordinate"},
        {"garbage.ply", header3 + "0 0 0\n1 zero 0\n0 1 0\n3 0 1 2\n", "cannot read 'zero' as float"},
        {"garbage_after_header.ply", header3 + "\x01\x02\xff binary junk", "cannot read"},
        {"short_ascii.ply", header3 + "0 0 0\n1 0 0\n0 1 0\n3 0 1\n", "file ends early"},
        {"truncated.ply", binary3 + std::string(30, '\0'), "declares 3 records but the file holds only 2"},
        {"count.ply",
         "ply\nformat binary_little_endian 1.0\nelement vertex 1000000\nproperty float x\nproperty float y\n"
         "property float z\nend_header\n0123456789ab",
         "declares 1000000 records but the file holds only 1"},
        {"billions.ply",
         "ply\nformat binary_little_endian 1.0\nelement vertex 18446744073709551615\nproperty double x\n"
         "end_header\n",
         "truncated body or count larger than the file"},
        {"billions_ascii.ply",
         "ply\nformat ascii 1.0\nelement vertex 4000000000\nproperty float x\nproperty float y\nproperty float z\n"
         "end_header\n0 0 0\n",
         "more than the file can hold"},
        {"long_line.ply", "ply\nformat ascii 1.0\ncomment " + std::string(1u << 21, 'a') + "\nend_header\n",
         "longer than 1 MB"},
        {"strip_index.ply",
         binary3.substr(0, binary3.size() - 11) +
             "element tristrips 1\nproperty list int int vertex_indices\nend_header\n" + std::string(36, '\0') +
             std::string("\x04\0\0\0\0\0\0\0\x01\0\0\0\x02\0\0\0\x07\0\0\0", 20),
         "triangle strip 0 refers to vertex 7"},
        {"grid_size.ply", range_grid_header("") + "0 0 0\n1 0 0\n0 1 0\n1 0\n0\n1 1\n1 2\n",
         "range_grid without 'obj_info num_cols' and 'num_rows'"},
        {"grid_count.ply",
         range_grid_header("obj_info num_cols 2\nobj_info num_rows 3\n") + "0 0 0\n1 0 0\n0 1 0\n1 0\n0\n1 1\n1 2\n",
         "range_grid has 4 cells, not num_cols x num_rows = 2 x 3"},
        {"grid_cell.ply",
         range_grid_header("obj_info num_cols 2\nobj_info num_rows 2\n") + "0 0 0\n1 0 0\n0 1 0\n2 0 1\n0\n1 1\n1 2\n",
         "range_grid cell 0 lists 2 vertices"},
        {"no_faces.ply", header3.substr(0, header3.find("element face")) + "end_header\n0 0 0\n1 0 0\n0 1 0\n",
         "no faces: nothing to smooth", true},
    };
}

}  // namespace bad_inputs
