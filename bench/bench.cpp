// gls_bench: end-to-end figures for the in-core solvers side by side on one synthetic scan.
// Each solver runs in its own child process so that its peak resident memory is its own.
//   gls_bench [--vertices N] [--lambda L] [--solvers cg,direct] [--shape torus] [--runs R]
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "cli/huge_pages.h"
#include "io/ply.h"
#include "solve/gls.h"
#include "tools/compare.h"
#include "tools/synth.h"

namespace {

double now() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

struct Figures {
    double read = 0, assemble = 0, solve = 0, write = 0, total = 0;
    long long iterations = 0;
    double residual = 0;
    long peak_kib = 0;
};

Figures run(const std::string& in, const std::string& out, gls::SolverKind solver, double lambda) {
    Figures f;
    const double t0 = now();
    gls::PlyFile ply = gls::read_ply(in);
    const gls::Mesh mesh = gls::extract_mesh(ply, in);
    const double t1 = now();
    gls::SmoothOptions options;
    options.barycenter_weight = lambda;
    options.solver = solver;
    const gls::SmoothResult result = gls::smooth(mesh, {}, options);
    const double t2 = now();
    gls::store_positions(ply, mesh, result.positions);
    gls::write_ply(ply, out, ply.format);
    const double t3 = now();
    f.read = t1 - t0;
    f.assemble = result.assemble_seconds;
    f.solve = result.solve_seconds;
    f.write = t3 - t2;
    f.total = t3 - t0;
    f.iterations = result.iterations;
    f.residual = result.residual;
    return f;
}

// Runs `run` in a fresh child process (fork + exec: OpenMP's thread pool does not survive a
// bare fork) and returns its figures with the child's own peak RSS.
Figures isolated(const char* self, const std::string& in, const std::string& out, gls::SolverKind solver,
                 double lambda) {
    int pipe_fd[2];
    if (pipe(pipe_fd) != 0) std::exit(1);
    const std::string kind = solver == gls::SolverKind::direct ? "direct" : "cg";
    const std::string lambda_text = std::to_string(lambda);
    const pid_t child = fork();
    if (child == 0) {
        dup2(pipe_fd[1], 1);
        close(pipe_fd[0]);
        close(pipe_fd[1]);
        execl(self, self, "--child", kind.c_str(), in.c_str(), out.c_str(), lambda_text.c_str(), static_cast<char*>(nullptr));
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
        std::fprintf(stderr, "gls_bench: %s run failed\n", kind.c_str());
        std::exit(1);
    }
    f.peak_kib = usage.ru_maxrss;
    return f;
}

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 0 : v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
    gls::reexec_with_huge_pages(argv);
    if (argc == 6 && std::string(argv[1]) == "--child") {
        const auto kind = std::string(argv[2]) == "direct" ? gls::SolverKind::direct : gls::SolverKind::conjugate_gradient;
        const Figures f = run(argv[3], argv[4], kind, std::strtod(argv[5], nullptr));
        return write(1, &f, sizeof f) == sizeof f ? 0 : 1;
    }
    std::uint64_t vertices = 1000000;
    double lambda = 0.05;
    std::string solvers = "cg,direct", shape = "torus", dir = "/tmp";
    int runs = 3;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        auto value = [&]() -> std::string {
            if (i + 1 >= argc) {
                std::fprintf(stderr, "gls_bench: %s needs a value\n", a.c_str());
                std::exit(2);
            }
            return argv[++i];
        };
        if (a == "--vertices") vertices = std::strtoull(value().c_str(), nullptr, 10);
        else if (a == "--lambda") lambda = std::strtod(value().c_str(), nullptr);
        else if (a == "--solvers") solvers = value();
        else if (a == "--shape") shape = value();
        else if (a == "--runs") runs = std::max(1, std::atoi(value().c_str()));
        else if (a == "--dir") dir = value();
        else {
            std::fprintf(stderr, "usage: gls_bench [--vertices N] [--lambda L] [--solvers cg,direct] [--shape S] [--runs R] [--dir D]\n");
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
    std::printf("gls_bench: %s, %llu vertices, %llu faces, noise 0.2 h, lambda %g, %ld cores, host %s\n", shape.c_str(),
                static_cast<unsigned long long>(report.vertices), static_cast<unsigned long long>(report.faces), lambda,
                sysconf(_SC_NPROCESSORS_ONLN), host);
    std::fflush(stdout);
    std::printf("%-7s %5s %8s %9s %8s %8s %9s %6s %9s %9s\n", "solver", "runs", "read_s", "assemble", "solve_s",
                "write_s", "total_s", "iters", "residual", "peak_MiB");
    std::vector<std::string> outputs;
    for (const std::string name : {"cg", "direct"}) {
        if (solvers.find(name) == std::string::npos) continue;
        const auto kind = name == "cg" ? gls::SolverKind::conjugate_gradient : gls::SolverKind::direct;
        const std::string out = base + "_" + name + ".ply";
        const int count = kind == gls::SolverKind::direct ? 1 : runs;
        std::vector<double> read, assemble, solve, write, total;
        Figures last;
        long peak = 0;
        for (int r = 0; r < count; ++r) {
            last = isolated(argv[0], noisy, out, kind, lambda);
            read.push_back(last.read);
            assemble.push_back(last.assemble);
            solve.push_back(last.solve);
            write.push_back(last.write);
            total.push_back(last.total);
            peak = std::max(peak, last.peak_kib);
        }
        std::printf("%-7s %5d %8.3f %9.3f %8.3f %8.3f %9.3f %6lld %9.2e %9.1f\n", name.c_str(), count, median(read),
                    median(assemble), median(solve), median(write), median(total), last.iterations, last.residual,
                    peak / 1024.0);
        std::fflush(stdout);
        outputs.push_back(out);
    }
    const gls::Mesh truth = gls::extract_mesh(gls::read_ply(clean), clean);
    for (const auto& out : outputs) {
        const gls::Mesh result = gls::extract_mesh(gls::read_ply(out), out);
        std::printf("%s vs clean: %s\n", out.c_str(), gls::to_json(gls::compare_meshes(result, truth)).c_str());
    }
    if (outputs.size() == 2) {
        const gls::Mesh a = gls::extract_mesh(gls::read_ply(outputs[0]), outputs[0]);
        const gls::Mesh b = gls::extract_mesh(gls::read_ply(outputs[1]), outputs[1]);
        const gls::Comparison c = gls::compare_meshes(a, b);
        std::printf("cg vs direct: max %.3g h, rms %.3g h\n", c.max_h, c.rms_h);
    }
    for (const auto& f : outputs) std::remove(f.c_str());
    std::remove(noisy.c_str());
    std::remove(clean.c_str());
    return 0;
}
