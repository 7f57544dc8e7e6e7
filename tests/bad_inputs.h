// The table of broken PLY files every reader test and the CLI test go through: each with the
// words its one-line error must contain.
#pragma once

#include <string>
#include <vector>

namespace bad_inputs {

struct Case {
    std::string name;      // a file name for it
    std::string bytes;
    std::string expected;  // part of the message
};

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
        {"type.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float16 x\nend_header\n", "unknown type 'float16'"},
        {"twice.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float x\nend_header\n",
         "declared twice"},
        {"overflow.ply", "ply\nformat ascii 1.0\nelement vertex 99999999999999999999999\nend_header\n", "overflows 64 bits"},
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
    };
}

}  // namespace bad_inputs
