// gls_bench: end-to-end figures (read, smooth, write) for the in-core CG solve, the
// out-of-core stream (file to file through spill files) and the direct solve, side by side on
// one synthetic noisy scan. Every run is its own process (fork + exec), so its peak resident
// memory is its own; times are medians.
//   gls_bench [--vertices N] [--shape torus] [--modes cg,stream,direct] [--lambdas 0.05,0.01]
//             [--threads 2,1] [--runs 3] [--patch-vertices 0 (auto)] [--budget MiB (0: 1/4 RAM)]
//             [--dir /tmp]
#include <omp.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "cli/huge_pages.h"
#include "io/ply.h"
#include "run/run.h"
#include "solve/gls.h"
#include "tools/compare.h"
#include "tools/synth.h"

namespace {

struct Figures {
    double read = 0, prepare = 0, solve = 0, write = 0, total = 0;
    long long iterations = 0;
    double residual = 0;
    long peak_kib = 0;
};

struct Run {
    std::string mode;
    double lambda;
    int threads;
    std::uint64_t patch_vertices;
    std::uint64_t budget_mib;
};

// One run through the library's run layer, as `gls smooth` makes it.
Figures run_here(const Run& run, const std::string& in, const std::string& out) {
    omp_set_num_threads(run.threads);
    gls::RunOptions options;
    options.lambda_rule = gls::LambdaRule::given;
    options.patches.smooth.barycenter_weight = run.lambda;
    options.patches.patch_vertices = run.patch_vertices;
    options.memory_budget = run.budget_mib << 20;
    options.mode = run.mode == "stream" ? gls::RunMode::out_of_core : gls::RunMode::in_core;
    if (run.mode == "direct") options.patches.smooth.solver = gls::SolverKind::direct;
    const gls::RunReport report = gls::smooth_file(in, out, options);
    const gls::RunReport::Seconds& s = report.seconds;
    Figures f;
    f.read = s.read;
    f.prepare = report.out_of_core ? s.partition + s.boundary : s.assemble;
    f.solve = s.solve;
    f.write = s.blend + s.write;
    f.total = s.total;
    f.iterations = report.max_iterations;
    f.residual = report.residual;
    return f;
}

// Runs one configuration in a fresh process: OpenMP's threads do not survive a bare fork.
Figures run_child(const char* self, const Run& run, const std::string& in, const std::string& out) {
    int pipe_fd[2];
    if (pipe(pipe_fd) != 0) std::exit(1);
    const std::string lambda = std::to_string(run.lambda), threads = std::to_string(run.threads),
                      patch = std::to_string(run.patch_vertices), budget = std::to_string(run.budget_mib);
    const pid_t child = fork();
    if (child == 0) {
        dup2(pipe_fd[1], 1);
        close(pipe_fd[0]);
        close(pipe_fd[1]);
        execl(self, self, "--child", run.mode.c_str(), lambda.c_str(), threads.c_str(), patch.c_str(), budget.c_str(),
              in.c_str(), out.c_str(), static_cast<char*>(nullptr));
        _exit(127);
    }
    close(pipe_fd[1]);
    Figures f;
    const bool got = read(pipe_fd[0], &f, sizeof f) == sizeof f;
    close(pipe_fd[0]);
    int status = 0;
    struct rusage usage {};
    wait4(child, &status, 0, &usage);
    if (!got || !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
        std::fprintf(stderr, "gls_bench: %s run failed\n", run.mode.c_str());
        std::exit(1);
    }
    f.peak_kib = usage.ru_maxrss;
    return f;
}

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 0 : v[v.size() / 2];
}

template <typename T>
std::vector<T> list(const std::string& text, T (*parse)(const std::string&)) {
    std::vector<T> out;
    std::stringstream in(text);
    for (std::string item; std::getline(in, item, ',');)
        if (!item.empty()) out.push_back(parse(item));
    return out;
}

}  // namespace

int main(int argc, char** argv) {
    gls::reexec_with_huge_pages(argv);
    gls::tune_allocator();  // as gls itself runs
    if (argc == 9 && std::string(argv[1]) == "--child") {
        const Run run{argv[2], std::strtod(argv[3], nullptr), std::atoi(argv[4]), std::strtoull(argv[5], nullptr, 10),
                      std::strtoull(argv[6], nullptr, 10)};
        Figures f;
        try {
            f = run_here(run, argv[7], argv[8]);
        } catch (const std::exception& e) {
            std::fprintf(stderr, "gls_bench: %s\n", e.what());
            return 1;
        }
        return write(1, &f, sizeof f) == sizeof f ? 0 : 1;
    }
    std::uint64_t vertices = 1000000, patch_vertices = 0, budget_mib = 0;
    std::string shape = "torus", modes = "cg,stream,direct", lambdas = "0.05", threads = "2", dir = "/tmp";
    int runs = 3;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (i + 1 >= argc) {
            std::fprintf(
                stderr,
                "usage: gls_bench [--vertices N] [--shape S] [--modes cg,patches,direct] "
                "[--lambdas L,...] [--threads T,...] [--runs R] [--patch-vertices N] [--budget MiB] [--dir D]\n");
            return 2;
        }
        const std::string value = argv[++i];
        if (a == "--vertices") vertices = std::strtoull(value.c_str(), nullptr, 10);
        else if (a == "--shape") shape = value;
        else if (a == "--modes") modes = value;
        else if (a == "--lambdas") lambdas = value;
        else if (a == "--threads") threads = value;
        else if (a == "--runs") runs = std::max(1, std::atoi(value.c_str()));
        else if (a == "--patch-vertices") patch_vertices = std::strtoull(value.c_str(), nullptr, 10);
        else if (a == "--budget") budget_mib = std::strtoull(value.c_str(), nullptr, 10);
        else if (a == "--dir") dir = value;
        else {
            std::fprintf(stderr, "gls_bench: unknown option %s\n", a.c_str());
            return 2;
        }
    }
    gls::SynthOptions synth;
    synth.shape = gls::parse_shape(shape);
    synth.vertices = vertices;
    synth.noise = 0.2;
    const std::string base = dir + "/gls_bench_" + std::to_string(getpid());
    const std::string noisy = base + "_noisy.ply", clean = base + "_clean.ply";
    const gls::SynthReport report = gls::write_synthetic(synth, noisy, clean);
    char host[256] = "?";
    gethostname(host, sizeof host);
    std::printf(
        "gls_bench: %s, %llu vertices, %llu faces, noise 0.2 h, %ld cores, host %s, patches of %llu (0: auto), "
        "budget %llu MiB (0: 1/4 RAM)\n",
        shape.c_str(), static_cast<unsigned long long>(report.vertices), static_cast<unsigned long long>(report.faces),
        sysconf(_SC_NPROCESSORS_ONLN), host, static_cast<unsigned long long>(patch_vertices),
        static_cast<unsigned long long>(budget_mib));
    std::printf("%-8s %7s %3s %4s %7s %8s %8s %7s %8s %6s %9s %9s\n", "mode", "lambda", "thr", "runs", "read_s",
                "prepare", "solve_s", "write_s", "total_s", "iters", "residual", "peak_MiB");
    std::fflush(stdout);
    const auto lambda_list =
        list<double>(lambdas, [](const std::string& s) { return std::strtod(s.c_str(), nullptr); });
    const auto thread_list = list<int>(threads, [](const std::string& s) { return std::atoi(s.c_str()); });
    std::map<std::string, std::string> outputs;  // "mode lambda threads" -> file
    for (const std::string mode : {"cg", "stream", "direct"}) {
        if (modes.find(mode) == std::string::npos) continue;
        for (double lambda : lambda_list)
            for (int thread_count : thread_list) {
                // The direct solve is the slow reference: once, at the first thread count.
                if (mode == "direct" && thread_count != thread_list.front()) continue;
                const Run run{mode, lambda, thread_count, patch_vertices, budget_mib};
                char key[128];
                std::snprintf(key, sizeof key, "%s %g %d", mode.c_str(), lambda, thread_count);
                const std::string out = base + "_" + std::to_string(outputs.size()) + ".ply";
                const int count = mode == "direct" ? 1 : runs;
                std::vector<double> read, prepare, solve, write, total;
                Figures last;
                long peak = 0;
                for (int r = 0; r < count; ++r) {
                    last = run_child(argv[0], run, noisy, out);
                    read.push_back(last.read);
                    prepare.push_back(last.prepare);
                    solve.push_back(last.solve);
                    write.push_back(last.write);
                    total.push_back(last.total);
                    peak = std::max(peak, last.peak_kib);
                }
                std::printf("%-8s %7g %3d %4d %7.3f %8.3f %8.3f %7.3f %8.3f %6lld %9.2e %9.1f\n", mode.c_str(), lambda,
                            thread_count, count, median(read), median(prepare), median(solve), median(write),
                            median(total), last.iterations, last.residual, peak / 1024.0);
                std::fflush(stdout);
                outputs[key] = out;
            }
    }
    const gls::Mesh truth = gls::extract_mesh(gls::read_ply(clean), clean);
    for (const auto& [key, file] : outputs) {
        const gls::Mesh result = gls::extract_mesh(gls::read_ply(file), file);
        const gls::Comparison c = gls::compare_meshes(result, truth);
        std::printf("%-18s vs ground truth: rms %.4f h, normals %.3f deg, volume %+.5f %%", key.c_str(), c.rms_h,
                    c.normal_angle_degrees, c.volume_change_percent);
        char direct_key[64];
        const double lambda = std::strtod(key.substr(key.find(' ') + 1).c_str(), nullptr);
        std::snprintf(direct_key, sizeof direct_key, "direct %g %d", lambda, thread_list.front());
        if (outputs.count(direct_key) && key != direct_key) {
            const gls::Mesh direct = gls::extract_mesh(gls::read_ply(outputs[direct_key]), outputs[direct_key]);
            std::printf("; vs direct: max %.2e h (float output)", gls::compare_meshes(result, direct).max_h);
        }
        std::printf("\n");
    }
    for (const auto& entry : outputs) std::remove(entry.second.c_str());
    std::remove(noisy.c_str());
    std::remove(clean.c_str());
    return 0;
}
