// gls io: output files that appear whole or not at all, and temporaries that never outlive
// the process. Every file gls creates goes through here: outputs keep what they replace
// (devices, FIFOs and symbolic links stay what they are), temporaries are created
// exclusively with unpredictable names (mkstemp / mkdtemp semantics, modes 0600 / 0700) and
// are removed on every error path and, in programs that ask for it, on fatal signals.
#pragma once

#include <cstdio>
#include <string>

#include "../core/error.h"

namespace gls {

/// A FILE* over the gzip stream of `descriptor` (which it takes over and closes): "rb" reads
/// and decompresses, "wb1" (or another level) compresses what is written. Throws IoError
/// naming `name` if zlib cannot start.
std::FILE* gzip_file(int descriptor, const char* mode, const std::string& name);
/// Whether `path` names a gzip-compressed file by its extension (".gz", any case).
bool gzip_name(const std::string& path);

/// An output file that appears only when complete. Where the bytes go depends on `path`:
/// - "-": standard output, directly;
/// - /dev/stdout, /dev/stderr, /dev/fd/N, /proc/self/fd/N (bash's >(cmd)): a copy of that
///   descriptor of this process, written directly (a file opened with >> is appended to);
/// - an existing device, FIFO or socket, or a path through another process's /proc: written
///   directly, streaming, with no temporary;
/// - a symbolic link (even a dangling one): its final target, replaced as below, the link kept;
///   a link of another user in a sticky world-writable directory (/tmp) is refused, as the
///   kernel's fs.protected_symlinks refuses to follow it;
/// - otherwise: a temporary beside the file (exclusive, unpredictable name), renamed over it
///   by commit(), with the mode of the file it replaces.
/// A path ending in ".gz" is written gzip-compressed (level 1: fast, for scans of gigabytes).
/// Destroyed without commit() (an error, an exception), it removes the temporary.
class OutputFile {
public:
    explicit OutputFile(const std::string& path);
    ~OutputFile();
    OutputFile(const OutputFile&) = delete;
    OutputFile& operator=(const OutputFile&) = delete;
    void write(const void* data, std::size_t size);
    void commit();
    const std::string& path() const { return path_; }

private:
    void open();
    std::string path_;    // as given
    std::string target_;  // the file renamed over at commit(); empty when written directly
    std::string temporary_;
    std::FILE* file_ = nullptr;
    int slot_ = -1;  // in the signal handler's list of temporaries
};

/// An empty file created exclusively in `directory` (mode 0600, name `prefix` + random +
/// `suffix`), removed when destroyed and on fatal signals.
class TemporaryFile {
public:
    TemporaryFile(const std::string& directory, const std::string& prefix, const std::string& suffix);
    ~TemporaryFile();
    TemporaryFile(const TemporaryFile&) = delete;
    TemporaryFile& operator=(const TemporaryFile&) = delete;
    const std::string& path() const { return path_; }

private:
    std::string path_;
    int slot_ = -1;
};

/// A new directory created exclusively in `parent` (mode 0700, name `prefix` + random),
/// removed with everything in it when destroyed and on fatal signals, unless keep() was
/// called.
class TemporaryDirectory {
public:
    TemporaryDirectory(const std::string& parent, const std::string& prefix);
    ~TemporaryDirectory();
    TemporaryDirectory(const TemporaryDirectory&) = delete;
    TemporaryDirectory& operator=(const TemporaryDirectory&) = delete;
    const std::string& path() const { return path_; }
    /// Leaves the directory in place at the end (and on signals).
    void keep();

private:
    std::string path_;
    int slot_ = -1;
};

/// Makes SIGINT, SIGTERM, SIGHUP and SIGPIPE remove every temporary still registered (output
/// temporaries, TemporaryFile, TemporaryDirectory), then die of the signal (status 128 + its
/// number in a shell); ignores SIGXFSZ so that a file-size limit is an ordinary write error. For
/// command-line programs: the library never installs handlers by itself. Signals ignored at
/// start (nohup) stay ignored. A SIGKILL cannot be caught: the finished output then simply
/// does not exist, and an `OUT.tmp-*` file or a spill directory may remain.
void remove_temporaries_on_signals();
/// For a program's error path: if a fatal signal's cleanup is running (whose removals may be
/// what failed), waits for it to end the process instead of exiting with the error.
void finish_signal_cleanup();

/// The descriptor an output path names in this process: 1 for "-" and /dev/stdout, 2 for
/// /dev/stderr, N for /dev/fd/N and /proc/self/fd/N; -1 for any other path.
int descriptor_of_path(const std::string& path);

/// Where temporary files go: `chosen` if not empty, else $TMPDIR, else /tmp.
std::string temporary_directory(const std::string& chosen);

/// True if `path` can be read more than once: a regular file (not "-", a pipe, a FIFO, a
/// device or a process substitution).
bool is_rereadable(const std::string& path);

/// Copies `source` ("-" = standard input) into `destination` (created with mode 0600 or
/// truncated, never through a symbolic link), for input that must be read more than once.
void spool_input(const std::string& source, const std::string& destination);

}  // namespace gls
