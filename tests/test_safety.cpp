// What gls must never do to a user's files: replace a device, FIFO or symbolic link with a
// regular file, leave temporaries behind on a signal, write through a planted link, or fail
// on input that can be read only once.
#include <fcntl.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>

#include <csignal>
#include <map>

#include "cli_fixture.h"
#include "face_elements.h"
#include "io/files.h"
#include "io/ply.h"
#include "run/json.h"
#include "stream/detail/spill.h"
#include "stream/memory.h"

namespace {

class Safety : public Cli {
protected:
    void SetUp() override {
        Cli::SetUp();
        const Outcome run = cli("synth sphere --vertices 3000 --noise 0.2 --out " + path("in.ply"));
        ASSERT_EQ(run.code, 0) << run.err;
        const Outcome reference = cli("smooth " + path("in.ply") + " " + path("reference.ply") + " --quiet");
        ASSERT_EQ(reference.code, 0) << reference.err;
        expected_ = read(path("reference.ply"));
    }
    static mode_t kind(const std::string& file) {
        struct stat status {};
        EXPECT_EQ(::lstat(file.c_str(), &status), 0) << file;
        return status.st_mode & S_IFMT;
    }
    // Entries of `folder` (a --tmp directory), which must be empty after any run.
    static std::vector<std::string> entries(const std::string& folder) {
        std::vector<std::string> names;
        for (const auto& entry : fs::directory_iterator(folder)) names.push_back(entry.path().filename().string());
        return names;
    }
    int shell(const std::string& command) const { return std::system(("bash -c '" + command + "'").c_str()); }
    std::string expected_;
};

TEST_F(Safety, FifoOutputIsWrittenIntoAndStaysAFifo) {
    ASSERT_EQ(::mkfifo(path("out.fifo").c_str(), 0600), 0);
    ASSERT_EQ(
        shell("timeout 60 cat " + path("out.fifo") + " > " + path("got.ply") + " & reader=$!; " + GLS_BINARY +
              " smooth " + path("in.ply") + " " + path("out.fifo") + " --quiet; status=$?; wait $reader; exit $status"),
        0);
    EXPECT_EQ(kind(path("out.fifo")), S_IFIFO);
    EXPECT_TRUE(read(path("got.ply")) == expected_);
}

TEST_F(Safety, CharacterDeviceOutputStaysADevice) {
    if (::geteuid() != 0) GTEST_SKIP() << "mknod needs root";
    // A null device of our own (the same numbers as /dev/null), never /dev/null itself.
    ASSERT_EQ(::mknod(path("null").c_str(), S_IFCHR | 0666, makedev(1, 3)), 0);
    const int usable = ::open(path("null").c_str(), O_WRONLY);
    if (usable < 0) GTEST_SKIP() << "device nodes cannot be opened here (a nodev mount)";
    ::close(usable);
    const Outcome run = cli("smooth " + path("in.ply") + " " + path("null") + " --quiet --report " + path("null"));
    EXPECT_EQ(run.code, 0) << run.err;
    EXPECT_EQ(kind(path("null")), S_IFCHR);
}

TEST_F(Safety, SymbolicLinksKeepPointingAtTheReplacedTarget) {
    fs::create_directories(path("real"));
    write("real/old.ply", "old");
    fs::create_symlink(path("real/old.ply"), path("link.ply"));
    fs::create_symlink("real/new.ply", path("dangling.ply"));  // relative, target not there yet
    fs::create_symlink(path("real/report.json"), path("report.json"));
    const Outcome run =
        cli("smooth " + path("in.ply") + " " + path("link.ply") + " --quiet --report " + path("report.json"));
    ASSERT_EQ(run.code, 0) << run.err;
    EXPECT_EQ(kind(path("link.ply")), S_IFLNK);
    EXPECT_TRUE(read(path("real/old.ply")) == expected_);
    EXPECT_EQ(kind(path("report.json")), S_IFLNK);
    EXPECT_NE(read(path("real/report.json")).find("\"vertices\""), std::string::npos);
    ASSERT_EQ(cli("smooth " + path("in.ply") + " " + path("dangling.ply") + " --quiet").code, 0);
    EXPECT_EQ(kind(path("dangling.ply")), S_IFLNK);
    EXPECT_TRUE(read(path("real/new.ply")) == expected_);
    for (const auto& name : entries(path("real"))) EXPECT_EQ(name.find(".tmp-"), std::string::npos) << name;
}

TEST_F(Safety, ReplacedFileKeepsItsMode) {
    write("out.ply", "old");
    fs::permissions(path("out.ply"), fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_read);
    ASSERT_EQ(cli("smooth " + path("in.ply") + " " + path("out.ply") + " --quiet").code, 0);
    EXPECT_EQ(fs::status(path("out.ply")).permissions(),
              fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_read);
}

TEST_F(Safety, DevStdoutAndProcessSubstitutionOutputs) {
    // /dev/stdout as a link of our own (a broken gls would replace the real one), and /dev/fd/1.
    fs::create_symlink("/proc/self/fd/1", path("stdout"));
    ASSERT_EQ(shell(std::string(GLS_BINARY) + " smooth " + path("in.ply") + " " + path("stdout") + " --quiet > " +
                    path("a.ply")),
              0);
    EXPECT_TRUE(read(path("a.ply")) == expected_);
    EXPECT_EQ(kind(path("stdout")), S_IFLNK);
    ASSERT_EQ(shell(std::string(GLS_BINARY) + " smooth " + path("in.ply") + " /dev/fd/1 --quiet > " + path("c.ply")),
              0);
    EXPECT_TRUE(read(path("c.ply")) == expected_);
    // Appended to, as `>>` asks, not truncated.
    write("log.ply", "before\n");
    ASSERT_EQ(
        shell(std::string(GLS_BINARY) + " smooth " + path("in.ply") + " /dev/stdout --quiet >> " + path("log.ply")), 0);
    EXPECT_TRUE(read(path("log.ply")) == "before\n" + expected_);
    // bash's >(cmd): the reader may finish after gls; wait for its file to be whole.
    ASSERT_EQ(
        shell(std::string(GLS_BINARY) + " smooth " + path("in.ply") + " >(cat > " + path("b.ply") +
              ") --quiet; for i in $(seq 200); do [ $(stat -c %s " + path("b.ply") + " 2>/dev/null || echo 0) -ge " +
              std::to_string(expected_.size()) + " ] && break; sleep 0.05; done"),
        0);
    EXPECT_TRUE(read(path("b.ply")) == expected_);
}

TEST_F(Safety, AnotherUsersLinkInASharedDirectoryIsNotFollowed) {
    if (::geteuid() != 0) GTEST_SKIP() << "giving a link to another user needs root";
    fs::create_directories(path("shared"));
    fs::permissions(path("shared"), fs::perms::all | fs::perms::sticky_bit);
    write("victim.txt", "precious");
    fs::create_symlink(path("victim.txt"), path("shared/out.ply"));
    ASSERT_EQ(::lchown(path("shared/out.ply").c_str(), 12345, 12345), 0);
    const Outcome run = cli("smooth " + path("in.ply") + " " + path("shared/out.ply"));
    EXPECT_EQ(run.code, 1);
    EXPECT_NE(run.err.find("not followed"), std::string::npos) << run.err;
    EXPECT_EQ(read(path("victim.txt")), "precious");
    // Our own link there is followed.
    ASSERT_EQ(::lchown(path("shared/out.ply").c_str(), 0, 0), 0);
    EXPECT_EQ(cli("smooth " + path("in.ply") + " " + path("shared/out.ply") + " --quiet").code, 0);
    EXPECT_TRUE(read(path("victim.txt")) == expected_);
}

TEST_F(Safety, PipesAndProcessSubstitutionAsInputInEveryMode) {
    for (const std::string mode : {"", " --in-core", " --out-of-core --patch-vertices 500"}) {
        fs::create_directories(path("tmp"));
        const std::string out = path("out.ply");
        ASSERT_EQ(shell(std::string(GLS_BINARY) + " smooth <(cat " + path("in.ply") + ") " + out + " --quiet --tmp " +
                        path("tmp") + mode),
                  0)
            << mode;
        if (mode.find("out-of-core") == std::string::npos) {
            EXPECT_TRUE(read(out) == expected_) << mode;
        } else {
            ASSERT_EQ(cli("smooth " + path("in.ply") + " " + path("direct.ply") + " --quiet" + mode).code, 0);
            EXPECT_TRUE(read(out) == read(path("direct.ply")));
        }
        EXPECT_TRUE(entries(path("tmp")).empty()) << mode;
    }
}

TEST_F(Safety, SigpipeOnStandardOutputLeavesNoSpool) {
    fs::create_directories(path("tmp"));
    // head exits after 100 bytes; gls then dies of SIGPIPE and must remove its stdin spool.
    ASSERT_EQ(shell("set -o pipefail; " + std::string(GLS_BINARY) + " smooth - - --quiet --tmp " + path("tmp") + " < " +
                    path("in.ply") + " | head -c 100 > /dev/null; echo ${PIPESTATUS[0]} > " + path("status.txt")),
              0);
    // Killed by SIGPIPE, or (where the test runner ignores it, which gls keeps) a write error.
    const int status = std::stoi(read(path("status.txt")));
    EXPECT_TRUE(status == 128 + SIGPIPE || status == 1) << status;
    EXPECT_TRUE(entries(path("tmp")).empty());
}

TEST_F(Safety, SigtermOutOfCoreLeavesNoSpillDirectoryNorSpool) {
    ASSERT_EQ(cli("synth torus --vertices 200000 --noise 0.2 --out " + path("big.ply")).code, 0);
    fs::create_directories(path("tmp"));
    // Once the first patch result exists, mid-solve: what scancel and a Slurm time limit send.
    ASSERT_EQ(
        shell(std::string(GLS_BINARY) + " smooth - " + path("out.ply") +
              " --out-of-core --patch-vertices 5000 --quiet --tmp " + path("tmp") + " < " + path("big.ply") +
              " & pid=$!; for i in $(seq 600); do ls " + path("tmp") +
              "/*/pass1/*.res >/dev/null 2>&1 && break; sleep 0.05; done; kill -TERM $pid; wait $pid; echo $? > " +
              path("status.txt")),
        0);
    EXPECT_EQ(std::stoi(read(path("status.txt"))), 128 + SIGTERM);
    expect_no_output("out.ply");
    EXPECT_TRUE(entries(path("tmp")).empty());
}

TEST_F(Safety, TemporariesAreExclusiveAndPrivate) {
    const gls::TemporaryFile a(dir_.string(), "t-", ".ply"), b(dir_.string(), "t-", ".ply");
    EXPECT_NE(a.path(), b.path());
    EXPECT_EQ(fs::status(a.path()).permissions(), fs::perms::owner_read | fs::perms::owner_write);
    std::string kept;
    {
        gls::TemporaryDirectory directory(dir_.string(), "d-");
        EXPECT_EQ(fs::status(directory.path()).permissions(), fs::perms::owner_all);
        fs::create_directories(directory.path() + "/x/y");
        std::ofstream(directory.path() + "/x/y/z") << "z";
        kept = directory.path();
    }
    EXPECT_FALSE(fs::exists(kept));
    // A planted link is never written through.
    write("victim", "precious");
    fs::create_symlink(path("victim"), path("planted"));
    write("source", "bytes");
    EXPECT_THROW(gls::spool_input(path("source"), path("planted")), gls::Error);
    EXPECT_EQ(read(path("victim")), "precious");
}

TEST_F(Safety, LambdaTooSmallIsRefusedNotAnsweredWithGarbage) {
    for (const std::string lambda : {"1e-200", "1e-12", "1e-5"})
        for (const std::string mode : {" --in-core", " --out-of-core"}) {
            const Outcome run = cli("smooth " + path("in.ply") + " " + path("out.ply") + " --lambda " + lambda + mode);
            EXPECT_EQ(run.code, 1) << lambda << mode << ": " << run.err;
            EXPECT_NE(run.err.find("lambda"), std::string::npos) << run.err;
            expect_no_output("out.ply");
        }
    // With a fixed vertex the small-lambda system is regular (it is lambda = 0's).
    write("fixed.txt", "0\n");
    const Outcome held = cli("smooth " + path("in.ply") + " " + path("out.ply") + " --lambda 1e-12 --fixed " +
                             path("fixed.txt") + " --quiet");
    EXPECT_EQ(held.code, 0) << held.err;
}

TEST_F(Safety, UnconvergedWarningSaysWhatHappened) {
    const Outcome capped = cli("smooth " + path("in.ply") + " " + path("out.ply") + " --max-iterations 30");
    EXPECT_EQ(capped.code, 0) << capped.err;
    EXPECT_NE(capped.err.find("stopped at --max-iterations 30 "), std::string::npos) << capped.err;
    // A cap asked for is the user's choice, however far from converged: a warning, not an error.
    const Outcome one = cli("smooth " + path("in.ply") + " " + path("one.ply") + " --max-iterations 1");
    EXPECT_EQ(one.code, 0) << one.err;
    EXPECT_NE(one.err.find("stopped at --max-iterations 1 "), std::string::npos) << one.err;
    // A loose tolerance is met, not refused.
    const Outcome loose = cli("smooth " + path("in.ply") + " " + path("loose.ply") + " --tolerance 0.05 --quiet");
    EXPECT_EQ(loose.code, 0) << loose.err;
}

std::vector<double> positions_of(const std::string& file) {
    return gls::extract_mesh(gls::read_ply(file), file).positions;
}

TEST_F(Safety, TriangleStripsSmoothLikeTheirFaceListInEveryMode) {
    write("strips.ply", face_elements::strips_file(40, 30));
    write("faces.ply", face_elements::faces_file(40, 30));
    for (const std::string mode : {" --in-core", " --out-of-core --patch-vertices 300"}) {
        const Outcome strips = cli("smooth " + path("strips.ply") + " " + path("strips_out.ply") + mode);
        ASSERT_EQ(strips.code, 0) << strips.err;
        EXPECT_NE(strips.err.find("2262 faces (triangles from tristrips)"), std::string::npos) << strips.err;
        ASSERT_EQ(cli("smooth " + path("faces.ply") + " " + path("faces_out.ply") + " --quiet" + mode).code, 0);
        EXPECT_EQ(positions_of(path("strips_out.ply")), positions_of(path("faces_out.ply"))) << mode;
        EXPECT_NE(positions_of(path("strips_out.ply")), positions_of(path("strips.ply"))) << "smoothed";
        EXPECT_NE(read(path("strips_out.ply")).find("element tristrips 2\n"), std::string::npos) << "kept as it was";
    }
}

TEST_F(Safety, RangeGridSmoothsInCoreAndIsRefusedOutOfCore) {
    write("grid.ply", face_elements::range_grid_file(30, 20, 5, {0, 1, 30, 250, 251}));
    const Outcome run = cli("smooth " + path("grid.ply") + " " + path("out.ply"));
    ASSERT_EQ(run.code, 0) << run.err;
    EXPECT_NE(run.err.find("(triangles from range_grid)"), std::string::npos) << run.err;
    EXPECT_NE(positions_of(path("out.ply")), positions_of(path("grid.ply")));
    EXPECT_NE(read(path("out.ply")).find("element range_grid 600\n"), std::string::npos);
    const Outcome streamed = cli("smooth " + path("grid.ply") + " " + path("streamed.ply") + " --out-of-core");
    EXPECT_EQ(streamed.code, 1);
    EXPECT_NE(streamed.err.find("range_grid"), std::string::npos) << streamed.err;
    expect_no_output("streamed.ply");
}

TEST_F(Safety, SlurmArrayWithAStepAndAStagedReportWithTheShardsFigures) {
    const std::string work = " --work " + path("work");
    Outcome run = cli("partition " + path("in.ply") + work + " --quiet --patch-vertices 400");
    ASSERT_EQ(run.code, 0) << run.err;
    const int patches = std::stoi(run.out);
    ASSERT_GE(patches, 4);
    // sbatch --array=3-17:2 gives 8 tasks numbered 3, 5, ..., 17.
    for (int task = 3; task <= 17; task += 2)
        ASSERT_EQ(std::system(("SLURM_ARRAY_TASK_ID=" + std::to_string(task) +
                               " SLURM_ARRAY_TASK_MIN=3 SLURM_ARRAY_TASK_MAX=17 SLURM_ARRAY_TASK_STEP=2 "
                               "SLURM_ARRAY_TASK_COUNT=8 " +
                               GLS_BINARY + " solve-patches" + work + " --quiet")
                                  .c_str()),
                  0)
            << task;
    run = cli("status" + work);
    EXPECT_NE(run.out.find(std::to_string(patches) + "/" + std::to_string(patches) + " patches solved"),
              std::string::npos)
        << run.out;
    run = cli("blend" + work + " " + path("staged.ply") + " --quiet --report " + path("r.json"));
    ASSERT_EQ(run.code, 0) << run.err;
    const std::string report = read(path("r.json"));
    EXPECT_EQ(report.find("\"solve\":0,"), std::string::npos) << report;
    EXPECT_EQ(report.find("\"max\":0,"), std::string::npos) << "iterations: " << report;
    EXPECT_EQ(report.find("\"partition\":0,"), std::string::npos) << report;
    EXPECT_EQ(
        std::system(("SLURM_ARRAY_TASK_ID=4 SLURM_ARRAY_TASK_MIN=3 SLURM_ARRAY_TASK_STEP=2 SLURM_ARRAY_TASK_COUNT=8 " +
                     std::string(GLS_BINARY) + " solve-patches" + work + " --quiet 2>/dev/null")
                        .c_str()) == 0,
        false)
        << "task 4 is not in 3-17:2";
}

TEST_F(Safety, VerticesInNoFaceKeepTheirInputNormals) {
    // A quad with normals and a fifth vertex in no face, normal (0.6, 0, 0.8).
    write("normals.ply",
          "ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float y\nproperty float z\n"
          "property float nx\nproperty float ny\nproperty float nz\nelement face 2\n"
          "property list uchar int vertex_indices\nend_header\n0 0 0 1 0 0\n1 0 0.1 1 0 0\n1 1 0 1 0 0\n"
          "0 1 0.1 1 0 0\n5 5 5 0.6 0 0.8\n3 0 1 2\n3 0 2 3\n");
    for (const std::string mode : {" --in-core", " --out-of-core"}) {
        ASSERT_EQ(cli("smooth " + path("normals.ply") + " " + path("out.ply") + " --quiet" + mode).code, 0) << mode;
        const gls::PlyFile out = gls::read_ply(path("out.ply"));
        EXPECT_EQ(gls::vertex_property(out, "nx", "out")[4], 0.6f) << mode;
        EXPECT_EQ(gls::vertex_property(out, "nz", "out")[4], 0.8f) << mode;
        EXPECT_LT(gls::vertex_property(out, "nx", "out")[0], 0.5f) << "recomputed on the faces" << mode;
    }
}

TEST_F(Safety, PinnedFeaturesRefusalAdvisesWhatTheCommandAccepts) {
    const Outcome partition = cli("partition " + path("in.ply") + " --work " + path("w") + " --features pinned-auto");
    EXPECT_EQ(partition.code, 2);
    EXPECT_EQ(partition.err.find("--in-core"), std::string::npos) << "partition refuses --in-core: " << partition.err;
    EXPECT_NE(partition.err.find("FILE or prop:NAME"), std::string::npos) << partition.err;
    EXPECT_NE(partition.err.find("--features auto"), std::string::npos) << partition.err;
    const Outcome streamed =
        cli("smooth " + path("in.ply") + " " + path("o.ply") + " --features pinned-auto --out-of-core");
    EXPECT_EQ(streamed.code, 2);
    EXPECT_NE(streamed.err.find("--in-core"), std::string::npos) << streamed.err;
    const Outcome in_core = cli("smooth " + path("in.ply") + " " + path("o.ply") +
                                " --features pinned-auto --quiet --report " + path("r.json"));
    ASSERT_EQ(in_core.code, 0) << in_core.err;
    EXPECT_NE(read(path("r.json")).find("\"features\":"), std::string::npos) << "detection timed on its own";
}

// PCL and OpenVDB live in modules loaded on first use: a run that does not need them starts
// without them, and one that does, when they are missing, says which file and how to point at it.
TEST_F(Safety, HeavyLibrariesLoadOnlyWhenARunNeedsThem) {
    ASSERT_EQ(::setenv("GLS_MODULE_DIR", path("no-modules").c_str(), 1), 0);
    const Outcome in_core = cli("smooth " + path("in.ply") + " " + path("a.ply") + " --quiet");
    const Outcome streamed = cli("smooth " + path("in.ply") + " " + path("b.ply") + " --out-of-core");
    const Outcome pinned = cli("smooth " + path("in.ply") + " " + path("c.ply") + " --features pinned-auto");
    ::unsetenv("GLS_MODULE_DIR");
    ASSERT_EQ(in_core.code, 0) << in_core.err;
    EXPECT_EQ(read(path("a.ply")), expected_);
    EXPECT_EQ(streamed.code, 1);
    EXPECT_NE(streamed.err.find("libgls-vdb.so"), std::string::npos) << streamed.err;
    EXPECT_NE(streamed.err.find("GLS_MODULE_DIR"), std::string::npos) << streamed.err;
    EXPECT_FALSE(fs::exists(path("b.ply")));
    EXPECT_EQ(pinned.code, 1);
    EXPECT_NE(pinned.err.find("libgls-pcl.so"), std::string::npos) << pinned.err;
    EXPECT_FALSE(fs::exists(path("c.ply")));
}

// --features auto is the crease mode, which every mode runs: in core, out of core and staged.
TEST_F(Safety, AutoFeaturesRunInEveryMode) {
    ASSERT_EQ(cli("synth cube --vertices 6000 --noise 0.1 --out " + path("cube.ply")).code, 0);
    const Outcome in_core = cli("smooth " + path("cube.ply") + " " + path("a.ply") + " --features auto --in-core");
    ASSERT_EQ(in_core.code, 0) << in_core.err;
    EXPECT_EQ(in_core.err.find(" 0 crease sides"), std::string::npos) << "the cube's edges are found: " << in_core.err;
    const Outcome streamed = cli("smooth " + path("cube.ply") + " " + path("b.ply") +
                                 " --features auto --out-of-core --patch-vertices 2000");
    ASSERT_EQ(streamed.code, 0) << streamed.err;
    ASSERT_EQ(
        cli("partition " + path("cube.ply") + " --work " + path("w") + " --features auto --patch-vertices 2000 -q")
            .code,
        0);
    ASSERT_EQ(cli("solve-patches --work " + path("w") + " -q").code, 0);
    ASSERT_EQ(cli("blend --work " + path("w") + " " + path("c.ply") + " -q").code, 0);
    EXPECT_EQ(read(path("b.ply")), read(path("c.ply"))) << "staged = one process";
    const Outcome compared = cli("compare " + path("b.ply") + " " + path("a.ply"));
    ASSERT_EQ(compared.code, 0) << compared.err;
    const double max_h = std::stod(compared.out.substr(compared.out.find("\"max_h\":") + 8));
    EXPECT_LT(max_h, 1e-4) << "out of core = in core with creases: " << compared.out;
}

TEST_F(Safety, DefaultBudgetFollowsTheCgroupAndTheSlurmJob) {
    fs::create_directories(path("cg/job"));
    fs::create_directories(path("cg/memory/v1job"));
    write("cg/job/memory.max", "1073741824\n");
    write("cg/memory/v1job/memory.limit_in_bytes", "2147483648\n");
    std::map<std::string, std::string> environment;
    auto lookup = [&](const char* name) -> const char* {
        const auto it = environment.find(name);
        return it == environment.end() ? nullptr : it->second.c_str();
    };
    const std::string root = path("cg");
    const std::uint64_t physical = 24ull << 30;
    EXPECT_EQ(gls::available_memory(physical, "", root, lookup), physical);
    EXPECT_EQ(gls::available_memory(physical, "0::/job\n", root, lookup), 1ull << 30) << "cgroup v2";
    EXPECT_EQ(gls::available_memory(physical, "4:memory:/v1job\n", root, lookup), 2ull << 30) << "cgroup v1";
    write("cg/job/memory.max", "max\n");
    EXPECT_EQ(gls::available_memory(physical, "0::/job\n", root, lookup), physical) << "no v2 limit";
    EXPECT_EQ(gls::available_memory(physical, "4:memory:/gone\n", root, lookup), physical) << "no v1 limit anywhere";
    environment["SLURM_MEM_PER_NODE"] = "512";
    EXPECT_EQ(gls::available_memory(physical, "4:memory:/v1job\n", root, lookup), 512ull << 20);
    environment["SLURM_TASKS_PER_NODE"] = "4(x2)";
    EXPECT_EQ(gls::available_memory(physical, "", root, lookup), 128ull << 20) << "a quarter for each of 4 tasks";
    // A limit on an ancestor (a Slurm job above its step) binds the step too.
    fs::create_directories(path("cg/job/step_0"));
    write("cg/job/memory.max", "1073741824\n");
    EXPECT_EQ(
        gls::available_memory(physical, "0::/job/step_0\n", root, [](const char*) -> const char* { return nullptr; }),
        1ull << 30);
    environment.clear();
    environment["SLURM_MEM_PER_CPU"] = "100";
    environment["SLURM_CPUS_ON_NODE"] = "3";
    EXPECT_EQ(gls::available_memory(physical, "", root, lookup), 300ull << 20);
    EXPECT_EQ(gls::working_budget(256ull << 20), (256ull << 20) - gls::process_overhead_bytes);
    EXPECT_EQ(gls::working_budget(1ull << 16), 1ull << 15) << "absurdly small budgets stay small";
}

// Needs root: a tmpfs of a few MiB as the spill file system.
class SmallDisk : public Safety {
protected:
    void SetUp() override {
        Safety::SetUp();
        if (::geteuid() != 0) GTEST_SKIP() << "mounting a tmpfs needs root";
        fs::create_directories(path("small"));
        if (std::system(("mount -t tmpfs -o size=3m tmpfs " + path("small") + " 2>/dev/null").c_str()) != 0)
            GTEST_SKIP() << "cannot mount a tmpfs here";
        mounted_ = true;
    }
    void TearDown() override {
        if (mounted_) std::system(("umount " + path("small")).c_str());
        Safety::TearDown();
    }
    bool mounted_ = false;
};

TEST_F(SmallDisk, SpillThatCannotFitIsRefusedAndAFullDiskLeavesNothing) {
    ASSERT_EQ(cli("synth torus --vertices 150000 --noise 0.2 --out " + path("big.ply")).code, 0);
    // Refused before reading: 150k vertices need about 4.8 MB of positions alone.
    Outcome run = cli("smooth " + path("big.ply") + " " + path("out.ply") + " --out-of-core --tmp " + path("small"));
    EXPECT_EQ(run.code, 1);
    EXPECT_NE(run.err.find("free; give --tmp a directory with more space"), std::string::npos) << run.err;
    expect_no_output("out.ply");
    EXPECT_TRUE(entries(path("small")).empty());
    // Standard input spooled into it: the disk fills mid-copy, a clear error, nothing left.
    run = cli("smooth - " + path("out.ply") + " --out-of-core --tmp " + path("small") + " < " + path("big.ply"));
    EXPECT_EQ(run.code, 1);
    EXPECT_NE(run.err.find("No space left on device"), std::string::npos) << run.err;
    expect_no_output("out.ply");
    EXPECT_TRUE(entries(path("small")).empty());
    // The output's own file system full: the temporary removed, no output.
    run = cli("smooth " + path("big.ply") + " " + path("small/out.ply") + " --quiet");
    EXPECT_EQ(run.code, 1);
    EXPECT_NE(run.err.find("No space left on device"), std::string::npos) << run.err;
    EXPECT_TRUE(entries(path("small")).empty());
}

// Spill files are written behind the passes, by threads of their own: a disk that fills
// must still stop the pass with the file's name and the reason.
TEST_F(SmallDisk, SpillWritersReportAFullDisk) {
    const std::vector<std::uint8_t> block(1u << 20, 7);
    const std::string file = path("small/spill.bin");
    try {
        gls::stream_detail::FileWriter out(file);
        for (int k = 0; k < 5; ++k) out.write(block.data(), block.size());
        out.close();
        ADD_FAILURE() << "5 MiB written to a 3 MiB file system";
    } catch (const gls::IoError& e) {
        EXPECT_NE(std::string(e.what()).find(file + ": write error: No space left on device"), std::string::npos)
            << e.what();
    }
    fs::remove(file);
    try {
        gls::stream_detail::Buckets out(path("small"), "vtx", 3, 64u << 10);
        for (int k = 0; k < 5 * 16; ++k) out.add(static_cast<std::uint32_t>(k % 3), block.data(), 64u << 10);
        out.finish();
        ADD_FAILURE() << "5 MiB routed to a 3 MiB file system";
    } catch (const gls::IoError& e) {
        EXPECT_NE(std::string(e.what()).find("No space left on device"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find(path("small")), std::string::npos) << e.what();
    }
}

TEST(Json, StringsEscapedAndNonFiniteNumbersNull) {
    gls::JsonObject json;
    json.text("path", "/tmp/a\"b\\c\nd").number("nan", std::nan("")).number("inf", HUGE_VAL).number("x", 0.5);
    EXPECT_EQ(json.str(), R"({"path":"/tmp/a\"b\\c\u000ad","nan":null,"inf":null,"x":0.5})");
}

TEST_F(Safety, ReportWithAQuoteInItsPathsAndNoMixingWithStandardOutput) {
    fs::create_directories(path("q\"uote"));
    const Outcome run =
        cli("smooth " + path("in.ply") + " " + path("out.ply") + " --out-of-core --keep-work --quiet --tmp '" +
            path("q\"uote") + "' --report " + path("r.json"));
    ASSERT_EQ(run.code, 0) << run.err;
    EXPECT_NE(read(path("r.json")).find("q\\\"uote"), std::string::npos) << read(path("r.json"));
    fs::remove_all(path("q\"uote"));
    const Outcome mixed = cli("smooth " + path("in.ply") + " - --report -");
    EXPECT_EQ(mixed.code, 2);
    EXPECT_TRUE(mixed.out.empty());
}

}  // namespace
