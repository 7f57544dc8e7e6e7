// The gls command line: exit codes, messages, no half-written output, properties carried
// through, streams.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "bad_inputs.h"
#include "cli_fixture.h"
#include "io/ply.h"
#include "tools/synth.h"

namespace {

TEST_F(Cli, HelpVersionAndUsageErrors) {
    EXPECT_EQ(cli("--help").code, 0);
    EXPECT_NE(cli("--help").out.find("gls smooth"), std::string::npos);
    const Outcome help = cli("smooth --help");
    EXPECT_EQ(help.code, 0);
    EXPECT_NE(help.out.find("--lambda"), std::string::npos);
    EXPECT_NE(help.out.find("recomputed"), std::string::npos);
    EXPECT_EQ(cli("synth --help").code, 0);
    EXPECT_EQ(cli("compare --help").code, 0);
    EXPECT_NE(cli("--version").out.find("gls "), std::string::npos);
    EXPECT_EQ(cli("").code, 2);
    EXPECT_EQ(cli("frobnicate").code, 2);
    EXPECT_EQ(cli("smooth only_one.ply").code, 2);
    EXPECT_EQ(cli("smooth a.ply b.ply --lambda abc").code, 2);
    EXPECT_EQ(cli("smooth a.ply b.ply --weights fancy").code, 2);
    EXPECT_EQ(cli("smooth a.ply b.ply --bogus").code, 2);
    EXPECT_EQ(cli("smooth a.ply b.ply --features auto --solver direct").code, 2) << "crease rows are CG's";
    EXPECT_EQ(cli("smooth a.ply b.ply --features auto --preconditioner ic").code, 2);
    EXPECT_EQ(cli("synth donut --out x.ply").code, 2);
}

// What users of other command-line tools expect: --opt=value, --, suggestions for typos, one
// pointer to the subcommand's help, sizes as 1GB or 1GiB, singular counts.
TEST_F(Cli, ConventionsOfOtherTools) {
    ASSERT_EQ(cli("synth torus --vertices=2000 --noise=0.2 --out=" + path("noisy.ply")).code, 0);
    Outcome run = cli("smooth " + path("noisy.ply") + " " + path("a.ply") + " --lambda=0.07 --memory-budget=1GB");
    ASSERT_EQ(run.code, 0) << run.err;
    ASSERT_EQ(cli("smooth --lambda 0.07 -- " + path("noisy.ply") + " " + path("b.ply")).code, 0);
    EXPECT_EQ(read(path("a.ply")), read(path("b.ply"))) << "--lambda=0.07 is --lambda 0.07";
    run = cli("smooth " + path("noisy.ply") + " " + path("c.ply") + " --out-of-core --patch-vertices 5000");
    ASSERT_EQ(run.code, 0) << run.err;
    EXPECT_NE(run.err.find("in 1 patch (halo"), std::string::npos) << run.err;
    EXPECT_NE(run.err.find(", 1 pass)"), std::string::npos) << run.err;

    run = cli("smooth a.ply b.ply --lamda 0.1");
    EXPECT_EQ(run.code, 2);
    EXPECT_NE(run.err.find("unknown option '--lamda' (did you mean --lambda?)"), std::string::npos) << run.err;
    EXPECT_NE(run.err.find("(see gls smooth --help)"), std::string::npos) << run.err;
    run = cli("smoth a.ply b.ply");
    EXPECT_EQ(run.code, 2);
    EXPECT_NE(run.err.find("did you mean smooth?"), std::string::npos) << run.err;
    run = cli("smooth only_one.ply");
    EXPECT_EQ(run.err.find("--help"), run.err.rfind("--help")) << "one pointer to the help: " << run.err;
    EXPECT_EQ(cli("smooth a.ply b.ply --in-core --out-of-core").code, 2);
    EXPECT_EQ(cli("smooth a.ply b.ply --in-core=yes").code, 2);
    EXPECT_EQ(cli("smooth a.ply b.ply --patch-vertices ' 5'").code, 2);
    EXPECT_EQ(cli("smooth a.ply b.ply --memory-budget ' 1G'").code, 2);
    EXPECT_EQ(cli("smooth a.ply b.ply --memory-budget 1XB").code, 2);
    const std::string version = cli("--version").out;
    EXPECT_NE(version.find("MPI"), std::string::npos) << version;
    EXPECT_NE(version.find("Python module"), std::string::npos) << version;
    EXPECT_NE(version.find("commit "), std::string::npos) << version;
}

// Off a terminal (as here) nothing but the summary, unless --progress or a batch scheduler
// asks for plain progress lines; status as JSON for job monitors.
// A report records every option, and --options replays them, the command line first.
TEST_F(Cli, ReportsReplayTheirOptions) {
    ASSERT_EQ(cli("synth sphere --vertices 3000 --noise 0.2 --out " + path("in.ply")).code, 0);
    const std::string in = path("in.ply");
    ASSERT_EQ(cli("smooth " + in + " " + path("a.ply") + " -q --lambda 0.1 --omega 3 --weights cotangent --ascii " +
                  "--out-of-core --patch-vertices 800 --report " + path("a.json"))
                  .code,
              0);
    const std::string a = read(path("a.json"));
    for (const char* field : {"\"lambda\":0.10000000000000001", "\"weights\":\"cotangent\"", "\"mode\":\"out-of-core\"",
                              "\"patch_vertices\":800", "\"output\":\"ascii\"", "\"memory_budget\":null"})
        EXPECT_NE(a.find(field), std::string::npos) << field << " in " << a;
    Outcome replay = cli("smooth " + in + " " + path("b.ply") + " -q --options " + path("a.json"));
    ASSERT_EQ(replay.code, 0) << replay.err;
    EXPECT_EQ(read(path("b.ply")), read(path("a.ply"))) << "the same run";
    replay = cli("smooth " + in + " " + path("c.ply") + " -q --options=" + path("a.json") +
                 " --lambda 0.2 --in-core --binary --report " + path("c.json"));
    ASSERT_EQ(replay.code, 0) << replay.err;
    const std::string c = read(path("c.json"));
    for (const char* field : {"\"lambda\":0.20000000000000001", "\"weights\":\"cotangent\"", "\"mode\":\"in-core\"",
                              "\"output\":\"binary_little_endian\""})
        EXPECT_NE(c.find(field), std::string::npos) << field << " in " << c;
    write("bad.json", "{\"options\": {\"lamda\": 1}}");
    replay = cli("smooth " + in + " " + path("d.ply") + " --options " + path("bad.json"));
    EXPECT_EQ(replay.code, 2);
    EXPECT_NE(replay.err.find("unknown option 'lamda'"), std::string::npos) << replay.err;
    write("bad.json", "not json");
    EXPECT_NE(cli("smooth " + in + " " + path("d.ply") + " --options " + path("bad.json")).err.find("is not JSON"),
              std::string::npos);
    EXPECT_FALSE(fs::exists(path("d.ply")));
    // A crease option other than this version's default (as an older version's report has):
    // ignored by a plain run, refused, naming both values, by one with --features auto.
    std::string older = a;
    const std::string flat = "\"crease_flat_degrees\":6";
    ASSERT_NE(older.find(flat), std::string::npos) << a;
    older.replace(older.find(flat), flat.size(), "\"crease_flat_degrees\":8");
    write("older.json", older);
    replay = cli("smooth " + in + " " + path("e.ply") + " -q --options " + path("older.json"));
    ASSERT_EQ(replay.code, 0) << replay.err;
    EXPECT_EQ(read(path("e.ply")), read(path("a.ply")));
    replay = cli("smooth " + in + " " + path("f.ply") + " -q --features auto --options " + path("older.json"));
    EXPECT_EQ(replay.code, 2);
    EXPECT_NE(replay.err.find("crease_flat_degrees 8 is not this version's 6"), std::string::npos) << replay.err;
    EXPECT_FALSE(fs::exists(path("f.ply")));
}

TEST_F(Cli, BatchLogsShowProgressAndStatusAsJson) {
    ASSERT_EQ(cli("synth torus --vertices 3000 --noise 0.2 --out " + path("noisy.ply")).code, 0);
    const std::string smooth = " smooth " + path("noisy.ply") + " " + path("out.ply") + " --out-of-core ";
    auto stderr_of = [&](const std::string& environment, const std::string& options) {
        const std::string command =
            environment + " " + std::string(GLS_BINARY) + smooth + options + " 2>" + path("err.txt");
        EXPECT_EQ(std::system(command.c_str()), 0);
        return read(path("err.txt"));
    };
    const std::string plain = stderr_of("env -u SLURM_JOB_ID -u PBS_JOBID", "");
    EXPECT_EQ(std::count(plain.begin(), plain.end(), '\n'), 1) << "the summary only: " << plain;
    for (const std::string& logged : {stderr_of("env -u SLURM_JOB_ID -u PBS_JOBID", "--progress"),
                                      stderr_of("SLURM_JOB_ID=7", ""), stderr_of("PBS_JOBID=7.server", "")}) {
        EXPECT_NE(logged.find(" s  read\n"), std::string::npos) << logged;
        EXPECT_NE(logged.find(" s  solve\n"), std::string::npos) << logged;
        EXPECT_EQ(logged.find('\r'), std::string::npos) << "plain lines, no redrawing";
    }
    EXPECT_EQ(stderr_of("SLURM_JOB_ID=7", "--quiet"), "");

    ASSERT_EQ(cli("partition " + path("noisy.ply") + " --work " + path("work") + " --patch-vertices 1000 -q").code, 0);
    const Outcome status = cli("status --work " + path("work") + " --json");
    ASSERT_EQ(status.code, 0) << status.err;
    EXPECT_NE(status.out.find("\"passes\":[{\"pass\":1,\"solved\":0,\"blended\":false}]"), std::string::npos)
        << status.out;
    // A work directory of another format is refused, naming both formats: the version alone may
    // be the same.
    std::string manifest = read(path("work/manifest"));
    const std::size_t format = manifest.find("\nformat ");
    ASSERT_NE(format, std::string::npos) << manifest;
    manifest.replace(format, manifest.find('\n', format + 1) - format, "\nformat 1");
    write("work/manifest", manifest);
    const Outcome old = cli("status --work " + path("work"));
    EXPECT_EQ(old.code, 1);
    EXPECT_NE(old.err.find("(work format 1), this is gls"), std::string::npos) << old.err;
    EXPECT_NE(old.err.find("partition again"), std::string::npos) << old.err;
}

TEST_F(Cli, BadInputExitsOneNamesTheFileAndLeavesNoOutput) {
    for (const auto& c : bad_inputs::cases()) {
        write(c.name, c.bytes);
        const Outcome run = cli("smooth " + path(c.name) + " " + path("out.ply"));
        EXPECT_EQ(run.code, 1) << c.name;
        EXPECT_NE(run.err.find(path(c.name)), std::string::npos) << run.err;
        EXPECT_NE(run.err.find(c.expected), std::string::npos) << c.name << ": " << run.err;
        EXPECT_EQ(std::count(run.err.begin(), run.err.end(), '\n'), 1) << "one line: " << run.err;
        expect_no_output("out.ply");
    }
    const Outcome missing = cli("smooth " + path("missing.ply") + " " + path("out.ply"));
    EXPECT_EQ(missing.code, 1);
    EXPECT_NE(missing.err.find("missing.ply: cannot open"), std::string::npos) << missing.err;
    expect_no_output("out.ply");
}

TEST_F(Cli, SmoothKeepsOrderFacesAndEveryOtherProperty) {
    gls::SynthOptions o;
    o.shape = gls::SynthShape::sphere;
    o.vertices = 2000;
    const gls::Mesh noisy = gls::make_synthetic(o).noisy;
    std::ostringstream text;
    text << "ply\nformat binary_big_endian 1.0\ncomment scanner: test\n";
    text << "element vertex " << noisy.vertex_count()
         << "\nproperty double x\nproperty double y\nproperty double z\nproperty uchar red\nproperty uchar green\n"
            "property uchar blue\nproperty float confidence\nproperty float nx\nproperty float ny\nproperty float nz\n";
    text << "element face " << noisy.face_count()
         << "\nproperty list uchar uint vertex_indices\nproperty int segment\n";
    text << "element camera 1\nproperty float f\nend_header\n";
    // Build the file through the library in ASCII, then re-encode big-endian.
    std::ostringstream body;
    for (std::uint64_t v = 0; v < noisy.vertex_count(); ++v)
        body << noisy.positions[3 * v] << " " << noisy.positions[3 * v + 1] << " " << noisy.positions[3 * v + 2] << " "
             << v % 256 << " " << (v * 7) % 256 << " 9 " << 0.5 + v << " 0 0 1\n";
    for (std::uint64_t f = 0; f < noisy.face_count(); ++f)
        body << "3 " << noisy.face_indices[3 * f] << " " << noisy.face_indices[3 * f + 1] << " "
             << noisy.face_indices[3 * f + 2] << " " << f << "\n";
    body << "35.5\n";
    std::string ascii = text.str();
    ascii.replace(ascii.find("binary_big_endian"), 17, "ascii");
    ascii += body.str();
    const gls::PlyFile input =
        gls::parse_ply(reinterpret_cast<const std::uint8_t*>(ascii.data()), ascii.size(), "generated");
    gls::write_ply(input, path("in.ply"), gls::PlyFormat::binary_big_endian);

    // The in-core solve, and the out-of-core driver with many patches: the same contract.
    for (const std::string mode : {"--in-core", "--out-of-core --patch-vertices 200"}) {
        SCOPED_TRACE(mode);
        const Outcome run = cli("smooth " + path("in.ply") + " " + path("out.ply") + " " + mode);
        ASSERT_EQ(run.code, 0) << run.err;
        EXPECT_NE(run.err.find("vertices"), std::string::npos);
        const gls::PlyFile output = gls::read_ply(path("out.ply"));
        EXPECT_EQ(output.format, gls::PlyFormat::binary_big_endian);
        ASSERT_EQ(output.elements.size(), 3u);
        EXPECT_EQ(output.header_lines.size(), 1u);
        EXPECT_EQ(output.elements[1].data, input.elements[1].data) << "faces unchanged";
        EXPECT_EQ(output.elements[2].data, input.elements[2].data) << "extra element unchanged";
        for (const char* name : {"red", "green", "blue", "confidence"})
            EXPECT_EQ(gls::vertex_property(output, name, "out"), gls::vertex_property(input, name, "in")) << name;
        const auto x_in = gls::vertex_property(input, "x", "in"), x_out = gls::vertex_property(output, "x", "out");
        EXPECT_NE(x_in, x_out) << "positions moved";
        const auto nx = gls::vertex_property(output, "nx", "out"), ny = gls::vertex_property(output, "ny", "out"),
                   nz = gls::vertex_property(output, "nz", "out");
        for (std::size_t v = 0; v < nx.size(); ++v) {
            EXPECT_NEAR(nx[v] * nx[v] + ny[v] * ny[v] + nz[v] * nz[v], 1.0, 1e-5);
            // Outward on a sphere: the normal points along the position.
            EXPECT_GT(nx[v] * x_out[v], -1e-3);
        }
    }
}

TEST_F(Cli, StreamsAndEndToEndFigures) {
    Outcome run =
        cli("synth torus --vertices 5000 --noise 0.2 --out " + path("noisy.ply") + " --clean " + path("clean.ply"));
    ASSERT_EQ(run.code, 0) << run.err;
    const std::string command = std::string(GLS_BINARY) + " smooth - - --quiet < " + path("noisy.ply") + " > " +
                                path("piped.ply") + " 2>" + path("err.txt");
    ASSERT_EQ(std::system(command.c_str()), 0) << read(path("err.txt"));
    EXPECT_EQ(read(path("err.txt")), "");
    run = cli("smooth " + path("noisy.ply") + " " + path("smoothed.ply") + " --quiet");
    ASSERT_EQ(run.code, 0) << run.err;
    EXPECT_EQ(read(path("piped.ply")), read(path("smoothed.ply")));
    run = cli("compare " + path("smoothed.ply") + " " + path("clean.ply"));
    ASSERT_EQ(run.code, 0) << run.err;
    EXPECT_NE(run.out.find("\"surface_rms_h\":"), std::string::npos) << run.out;
    EXPECT_NE(run.out.find("\"volume_change_percent\":"), std::string::npos);
    const Outcome noisy = cli("compare " + path("noisy.ply") + " " + path("clean.ply"));
    auto figure = [](const std::string& json, const std::string& key) {
        const auto at = json.find("\"" + key + "\":");
        return std::stod(json.substr(at + key.size() + 3));
    };
    EXPECT_LT(figure(run.out, "rms_h"), 0.5 * figure(noisy.out, "rms_h"));
    run = cli("smooth " + path("noisy.ply") + " " + path("ascii.ply") + " --ascii --quiet");
    ASSERT_EQ(run.code, 0) << run.err;
    EXPECT_EQ(read(path("ascii.ply")).rfind("ply\nformat ascii 1.0\n", 0), 0u);
    // Out of core, standard input is spooled and standard output streamed: the same bytes.
    const std::string streamed = std::string(GLS_BINARY) +
                                 " smooth - - --out-of-core --patch-vertices 500 --quiet --tmp " + dir_.string() +
                                 " < " + path("noisy.ply") + " > " + path("piped_ooc.ply") + " 2>" + path("err.txt");
    ASSERT_EQ(std::system(streamed.c_str()), 0) << read(path("err.txt"));
    run = cli("smooth " + path("noisy.ply") + " " + path("ooc.ply") + " --out-of-core --patch-vertices 500 --quiet");
    ASSERT_EQ(run.code, 0) << run.err;
    EXPECT_EQ(read(path("piped_ooc.ply")), read(path("ooc.ply")));
    for (const auto& entry : fs::directory_iterator(dir_))
        EXPECT_EQ(entry.path().filename().string().rfind("gls-", 0), std::string::npos)
            << "left behind: " << entry.path();
}

TEST_F(Cli, OutOfCoreWhenTheInCoreSolveExceedsTheBudget) {
    Outcome run = cli("synth torus --vertices 60000 --noise 0.2 --out " + path("noisy.ply"));
    ASSERT_EQ(run.code, 0) << run.err;
    fs::create_directories(path("work"));
    run = cli("smooth " + path("noisy.ply") + " " + path("small.ply") + " --memory-budget 16M --tmp " + path("work") +
              " --report " + path("report.json"));
    ASSERT_EQ(run.code, 0) << run.err;
    const std::string report = read(path("report.json"));
    EXPECT_NE(report.find("\"mode\":\"out-of-core\""), std::string::npos) << report;
    EXPECT_NE(report.find("\"memory_budget_bytes\":16777216"), std::string::npos) << report;
    for (const char* key : {"\"patches\":", "\"halo_rings\":", "\"passes\":", "\"iterations\":{\"max\":",
                            "\"residual\":", "\"solve\":", "\"blend\":", "\"peak_rss_bytes\":"})
        EXPECT_NE(report.find(key), std::string::npos) << key;
    EXPECT_TRUE(fs::is_empty(path("work"))) << "spill files removed";
    run = cli("smooth " + path("noisy.ply") + " " + path("kept.ply") + " --memory-budget 16M --tmp " + path("work") +
              " --keep-work");
    ASSERT_EQ(run.code, 0) << run.err;
    EXPECT_NE(run.err.find("work files kept in " + path("work")), std::string::npos) << run.err;
    EXPECT_FALSE(fs::is_empty(path("work")));
    EXPECT_EQ(read(path("kept.ply")), read(path("small.ply")));
    // The patches chosen for the budget do not depend on the thread count, nor the bytes.
    run =
        cli("smooth " + path("noisy.ply") + " " + path("one_thread.ply") + " --memory-budget 16M --threads 1 --quiet");
    ASSERT_EQ(run.code, 0) << run.err;
    EXPECT_EQ(read(path("one_thread.ply")), read(path("small.ply")));
    run = cli("smooth " + path("noisy.ply") + " " + path("big.ply") + " --memory-budget 1G --report " +
              path("report.json"));
    ASSERT_EQ(run.code, 0) << run.err;
    EXPECT_NE(read(path("report.json")).find("\"mode\":\"in-core\""), std::string::npos);
    EXPECT_EQ(cli("smooth " + path("noisy.ply") + " x.ply --memory-budget 12Q").code, 2);
    EXPECT_EQ(cli("smooth " + path("noisy.ply") + " x.ply --memory-budget 1M").code, 2);
    EXPECT_EQ(cli("smooth " + path("noisy.ply") + " x.ply --memory-budget 1e20").code, 2);
    EXPECT_EQ(cli("smooth " + path("noisy.ply") + " x.ply --out-of-core --features pinned-auto").code, 2);
    EXPECT_EQ(cli("smooth " + path("noisy.ply") + " x.ply --out-of-core --solver direct").code, 2);
}

TEST_F(Cli, KilledOutOfCoreRunLeavesNoOutputAndRerunWorks) {
    Outcome run = cli("synth torus --vertices 150000 --noise 0.2 --out " + path("big.ply"));
    ASSERT_EQ(run.code, 0) << run.err;
    fs::create_directories(path("work"));
    const std::string smooth = std::string(GLS_BINARY) + " smooth " + path("big.ply") + " " + path("out.ply") +
                               " --out-of-core --patch-vertices 10000 --quiet --tmp " + path("work");
    // SIGKILL once the first patch results exist: mid-solve.
    const std::string command =
        smooth + " & pid=$!; for i in $(seq 400); do ls " + path("work") +
        "/*/pass1/*.res >/dev/null 2>&1 && break; sleep 0.05; done; kill -9 $pid; wait $pid; echo $? > " +
        path("status.txt");
    ASSERT_EQ(std::system(("bash -c '" + command + "'").c_str()), 0);
    EXPECT_EQ(std::stoi(read(path("status.txt"))), 128 + SIGKILL);
    expect_no_output("out.ply");
    ASSERT_EQ(std::system((smooth + " 2>" + path("err.txt")).c_str()), 0) << read(path("err.txt"));
    ASSERT_TRUE(fs::exists(path("out.ply")));
    run = cli("smooth " + path("big.ply") + " " + path("again.ply") +
              " --out-of-core --patch-vertices 10000 --quiet --threads 1");
    ASSERT_EQ(run.code, 0) << run.err;
    EXPECT_EQ(read(path("out.ply")), read(path("again.ply")));
}

// The staged commands, as a scheduler's job array runs them: shards in any order, a shard
// killed and rerun, two passes; the same bytes as one process.
TEST_F(Cli, StagedShardsInAnyOrderGiveTheSameBytesAsOneProcess) {
    Outcome run = cli("synth torus --vertices 60000 --noise 0.2 --out " + path("in.ply"));
    ASSERT_EQ(run.code, 0) << run.err;
    const std::string options = " --patch-vertices 3000 --passes 2 --lambda 0.03";
    run = cli("smooth " + path("in.ply") + " " + path("single.ply") + " --out-of-core --quiet" + options);
    ASSERT_EQ(run.code, 0) << run.err;
    const std::string work = " --work " + path("work");
    run = cli("blend" + work + " " + path("early.ply"));
    EXPECT_EQ(run.code, 1);
    EXPECT_NE(run.err.find("not a partitioned work directory"), std::string::npos) << run.err;
    run = cli("partition " + path("in.ply") + work + " --quiet" + options);
    ASSERT_EQ(run.code, 0) << run.err;
    const int patches = std::stoi(run.out);
    EXPECT_EQ(patches, 20);
    run = cli("partition " + path("in.ply") + work + " --quiet --lambda 0.05 --patch-vertices 3000 --passes 2");
    EXPECT_EQ(run.code, 1);
    EXPECT_NE(run.err.find("different lambda"), std::string::npos) << run.err;
    for (int shard : {2, 0, 3, 1}) {
        run = cli("solve-patches" + work + " --quiet --shard " + std::to_string(shard) + "/4");
        ASSERT_EQ(run.code, 0) << run.err;
    }
    run = cli("solve-patches" + work + " --pass 2 --shard 0/1");
    EXPECT_EQ(run.code, 1) << "pass 2 needs pass 1 blended";
    run = cli("blend" + work + " --pass 1 --quiet");
    ASSERT_EQ(run.code, 0) << run.err;
    // Pass 2 as one shard, killed once it has finished some patches.
    const std::string shard =
        std::string(GLS_BINARY) + " solve-patches" + work + " --pass 2 --shard 0/1 --threads 1 --quiet";
    const std::string command = shard + " & pid=$!; for i in $(seq 400); do ls " + path("work") +
                                "/pass2/*.res >/dev/null 2>&1 && break; sleep 0.02; done; kill -9 $pid; wait $pid";
    std::system(("bash -c '" + command + "'").c_str());
    run = cli("status" + work);
    ASSERT_EQ(run.code, 0) << run.err;
    EXPECT_NE(run.out.find("pass 1: 20/20 patches solved, blended"), std::string::npos) << run.out;
    EXPECT_EQ(run.out.find("pass 2: 20/20"), std::string::npos) << "killed mid-way: " << run.out;
    run = cli("blend" + work + " " + path("staged.ply"));
    EXPECT_EQ(run.code, 1);
    EXPECT_NE(run.err.find("pass 2 is incomplete"), std::string::npos) << run.err;
    expect_no_output("staged.ply");
    run = cli("solve-patches" + work + " --pass 2 --quiet");  // no shard given: all patches
    ASSERT_EQ(run.code, 0) << run.err;
    run = cli("blend" + work + " " + path("staged.ply") + " --quiet");
    ASSERT_EQ(run.code, 0) << run.err;
    EXPECT_EQ(read(path("staged.ply")), read(path("single.ply")));
    // The scheduler's array index: Slurm's, offset by its first index.
    run = cli("status" + work);
    EXPECT_NE(run.out.find("pass 2: 20/20 patches solved, blended"), std::string::npos) << run.out;
    const Outcome slurm = cli("solve-patches" + work + " --pass 2 --quiet --shards 3");
    EXPECT_EQ(slurm.code, 2) << "--shards without an index";
    EXPECT_EQ(std::system(("SLURM_ARRAY_TASK_ID=7 SLURM_ARRAY_TASK_MIN=5 SLURM_ARRAY_TASK_COUNT=3 " +
                           std::string(GLS_BINARY) + " solve-patches" + work + " --pass 2 --quiet")
                              .c_str()),
              0);
}

// `mpirun -n N gls smooth`: the same bytes as one process for any N (as root in CI).
TEST_F(Cli, MpiRanksGiveTheSameBytesAsOneProcess) {
    const std::string mpirun = GLS_MPIRUN;
    if (mpirun.empty()) GTEST_SKIP() << "gls was built without MPI";
    // Light noise, so that the default lambda comes from the noise pass (about 0.09), not 0.05.
    Outcome run = cli("synth torus --vertices 30000 --noise 0.1 --out " + path("in.ply"));
    ASSERT_EQ(run.code, 0) << run.err;
    const std::string options = " --out-of-core --patch-vertices 2000 --passes 2 --quiet";
    run = cli("smooth " + path("in.ply") + " " + path("single.ply") + options + " --report " + path("r.json"));
    ASSERT_EQ(run.code, 0) << run.err;
    EXPECT_NE(read(path("r.json")).find("\"lambda_rule\":\"auto\""), std::string::npos);
    EXPECT_EQ(read(path("r.json")).find("\"lambda\":0.050000000000000003,"), std::string::npos) << "not 0.05";
    for (int ranks : {1, 2, 3}) {
        const std::string out = path("ranks" + std::to_string(ranks) + ".ply");
        const std::string command = mpirun + " --allow-run-as-root --oversubscribe -n " + std::to_string(ranks) + " " +
                                    GLS_BINARY + " smooth " + path("in.ply") + " " + out + options + " --tmp " +
                                    dir_.string() + " 2>" + path("err.txt");
        ASSERT_EQ(std::system(command.c_str()), 0) << read(path("err.txt"));
        EXPECT_EQ(read(out), read(path("single.ply"))) << ranks << " ranks";
    }
    for (const auto& entry : fs::directory_iterator(dir_))
        EXPECT_EQ(entry.path().filename().string().rfind("gls-", 0), std::string::npos)
            << "left behind: " << entry.path();
    const std::string missing = mpirun + " --allow-run-as-root --oversubscribe -n 2 " + GLS_BINARY + " smooth " +
                                path("missing.ply") + " " + path("out.ply") + " --out-of-core 2>" + path("err.txt");
    EXPECT_NE(std::system(missing.c_str()), 0);
    EXPECT_NE(read(path("err.txt")).find("missing.ply"), std::string::npos) << read(path("err.txt"));
    expect_no_output("out.ply");
}

}  // namespace

namespace {

TEST_F(Cli, InterruptedRunLeavesNoOutputAndNoTemporary) {
    Outcome run = cli("synth torus --vertices 1500000 --noise 0.2 --out " + path("big.ply"));
    ASSERT_EQ(run.code, 0) << run.err;
    // SIGINT is ignored by background jobs of a non-interactive shell, and gls keeps it so.
    for (int signal_number : {SIGTERM, SIGHUP}) {
        const std::string command = std::string(GLS_BINARY) + " smooth " + path("big.ply") + " " + path("out.ply") +
                                    " --quiet & pid=$!; sleep 1; kill -" + std::to_string(signal_number) +
                                    " $pid; wait $pid; echo $? > " + path("status.txt");
        ASSERT_EQ(std::system(command.c_str()), 0);
        EXPECT_EQ(std::stoi(read(path("status.txt"))), 128 + signal_number) << "killed by the signal";
        std::remove(path("status.txt").c_str());
        expect_no_output("out.ply");
    }
    // Killed while writing its output: the same.
    const std::string writing = "ulimit -f 20000; " + std::string(GLS_BINARY) + " smooth " + path("big.ply") + " " +
                                path("out.ply") + " --quiet --ascii 2>" + path("err.txt") + "; echo $? > " +
                                path("status.txt");
    ASSERT_EQ(std::system(("bash -c '" + writing + "'").c_str()), 0);
    EXPECT_NE(std::stoi(read(path("status.txt"))), 0) << "the file-size limit stops it";
    expect_no_output("out.ply");
}

}  // namespace
