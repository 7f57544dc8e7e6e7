// Output files, temporaries and their removal on fatal signals.
#include "files.h"

#include <dirent.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <climits>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <random>
#include <system_error>
#include <vector>

#include <zlib.h>

namespace gls {
namespace {

// Paths for the signal handler: fixed storage, so the handler only reads memory and makes
// async-signal-safe system calls. A slot is claimed, then filled, then published as ready;
// the handler only touches ready slots.
constexpr int max_temporaries = 256;
enum SlotState : int { slot_free, slot_claimed, slot_ready };
char temporaries[max_temporaries][PATH_MAX];
bool temporary_is_directory[max_temporaries];
std::atomic<int> slot_state[max_temporaries];

int register_temporary(const std::string& path, bool directory) {
    if (path.size() >= sizeof temporaries[0]) return -1;
    for (int i = 0; i < max_temporaries; ++i) {
        int expected = slot_free;
        if (slot_state[i].compare_exchange_strong(expected, slot_claimed)) {
            std::memcpy(temporaries[i], path.c_str(), path.size() + 1);
            temporary_is_directory[i] = directory;
            slot_state[i].store(slot_ready, std::memory_order_release);
            return i;
        }
    }
    return -1;
}

void unregister_temporary(int slot) {
    if (slot < 0) return;
    slot_state[slot].store(slot_claimed);
    temporaries[slot][0] = '\0';
    slot_state[slot].store(slot_free, std::memory_order_release);
}

struct DirectoryEntry {  // the kernel's linux_dirent64
    std::uint64_t inode;
    std::int64_t offset;
    unsigned short length;
    unsigned char type;
    char name[1];
};

// Removes `name` in directory `parent` and, for a directory, everything below it, with
// system calls only (openat, getdents64, unlinkat), so that a signal handler can call it.
// Returns whether `name` is gone. Entries that cannot be removed (busy on NFS, no permission,
// too deep) are left, and the removal still ends.
bool remove_tree(int parent, const char* name, int depth) {
    if (::unlinkat(parent, name, 0) == 0 || errno == ENOENT) return true;
    if (depth > 32) return false;
    const int directory = ::openat(parent, name, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
    if (directory < 0) return false;
    // Entries are removed while the directory is read: read it again while a pass removes some.
    for (bool removed = true; removed;) {
        removed = false;
        ::lseek(directory, 0, SEEK_SET);
        alignas(8) char buffer[4096];
        for (long got; (got = ::syscall(SYS_getdents64, directory, buffer, sizeof buffer)) > 0;) {
            for (long at = 0; at < got;) {
                const auto* entry = reinterpret_cast<const DirectoryEntry*>(buffer + at);
                at += entry->length;
                if (std::strcmp(entry->name, ".") == 0 || std::strcmp(entry->name, "..") == 0) continue;
                removed = remove_tree(directory, entry->name, depth + 1) || removed;
            }
        }
    }
    ::close(directory);
    return ::unlinkat(parent, name, AT_REMOVEDIR) == 0 || errno == ENOENT;
}

constexpr int cleanup_signals[] = {SIGINT, SIGTERM, SIGHUP, SIGPIPE};
std::atomic<bool> removing{false};

// Waits for the signal handler, running on another thread, to end the process.
[[noreturn]] void wait_for_the_handler() {
    for (;;) ::pause();
}

// The other cleanup signals are blocked while it runs (sa_mask), so it is entered once a thread.
extern "C" void remove_temporaries_and_die(int signal_number) {
    if (removing.exchange(true)) wait_for_the_handler();
    for (int i = 0; i < max_temporaries; ++i) {
        if (slot_state[i].load(std::memory_order_acquire) != slot_ready) continue;
        if (temporary_is_directory[i]) remove_tree(AT_FDCWD, temporaries[i], 0);
        else ::unlink(temporaries[i]);
    }
    // Die of the signal, so that the parent sees it (a shell loop stops on Ctrl-C; $? is 128 + it).
    struct sigaction action {};
    action.sa_handler = SIG_DFL;
    sigemptyset(&action.sa_mask);
    ::sigaction(signal_number, &action, nullptr);
    sigset_t pending;
    sigemptyset(&pending);
    sigaddset(&pending, signal_number);
    ::sigprocmask(SIG_UNBLOCK, &pending, nullptr);
    ::raise(signal_number);
    ::_exit(128 + signal_number);
}

std::string random_suffix() {
    static const char letters[] = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789";
    std::random_device entropy;
    std::string suffix(10, 'x');
    for (char& c : suffix) c = letters[entropy() % (sizeof letters - 1)];
    return suffix;
}

// Creates `prefix` + random + `suffix` exclusively (never through a symbolic link) with
// `mode`; returns its path and sets `descriptor`.
std::string create_exclusive(const std::string& prefix, const std::string& suffix, mode_t mode, int& descriptor) {
    for (int attempt = 0; attempt < 100; ++attempt) {
        const std::string path = prefix + random_suffix() + suffix;
        descriptor = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, mode);
        if (descriptor >= 0) return path;
        if (errno != EEXIST) throw IoError(path + ": cannot create: " + std::strerror(errno));
    }
    throw IoError(prefix + "*: cannot create a unique temporary name");
}

std::string parent_of(const std::string& path) {
    const auto slash = path.find_last_of('/');
    if (slash == std::string::npos) return ".";
    return slash == 0 ? "/" : path.substr(0, slash);
}

struct OutputTarget {
    std::string file;  // what is renamed over; empty: write `path` directly
};

// Follows symbolic links by hand so that a dangling link's target is still the one replaced.
OutputTarget resolve_output(const std::string& path) {
    struct stat status {};
    if (::stat(path.c_str(), &status) == 0) {
        if (S_ISDIR(status.st_mode)) throw IoError(path + ": is a directory");
        if (!S_ISREG(status.st_mode)) return {};
    }
    std::string current = path;
    for (int hops = 0; hops < 40; ++hops) {
        // Another process's descriptors (/proc/PID/fd/N): their files are theirs to manage.
        char parent[PATH_MAX];
        if (::realpath(parent_of(current).c_str(), parent) && std::strncmp(parent, "/proc/", 6) == 0) return {};
        struct stat link {};
        if (::lstat(current.c_str(), &link) != 0 || !S_ISLNK(link.st_mode)) return {current};
        // The kernel's fs.protected_symlinks rule: a link in a sticky world-writable directory
        // (/tmp) is followed only if it is ours or the directory owner's.
        struct stat folder {};
        if (::stat(parent, &folder) == 0 && (folder.st_mode & S_ISVTX) && (folder.st_mode & S_IWOTH) &&
            link.st_uid != ::geteuid() && link.st_uid != folder.st_uid)
            throw IoError(path + ": a symbolic link of another user in a shared directory; not followed");
        char buffer[PATH_MAX];
        const ssize_t length = ::readlink(current.c_str(), buffer, sizeof buffer - 1);
        if (length < 0) return {current};
        const std::string target(buffer, static_cast<std::size_t>(length));
        current = target[0] == '/' ? target : parent_of(current) + "/" + target;
    }
    throw IoError(path + ": too many levels of symbolic links");
}

std::string display_name(const std::string& path) { return path == "-" ? std::string("<stdout>") : path; }

}  // namespace

int descriptor_of_path(const std::string& path) {
    if (path == "-" || path == "/dev/stdout") return 1;
    if (path == "/dev/stderr") return 2;
    for (const std::string prefix : {"/dev/fd/", "/proc/self/fd/"}) {
        if (path.compare(0, prefix.size(), prefix) != 0 || path.size() == prefix.size()) continue;
        int descriptor = 0;
        for (std::size_t k = prefix.size(); k < path.size(); ++k) {
            if (path[k] < '0' || path[k] > '9' || descriptor > 1000000) return -1;
            descriptor = 10 * descriptor + (path[k] - '0');
        }
        return descriptor;
    }
    return -1;
}

void remove_temporaries_on_signals() {
    for (int signal_number : cleanup_signals) {
        struct sigaction action {
        }, previous{};
        action.sa_handler = remove_temporaries_and_die;
        sigemptyset(&action.sa_mask);
        for (int other : cleanup_signals) sigaddset(&action.sa_mask, other);
        ::sigaction(signal_number, &action, &previous);
        // A signal ignored at start (nohup, background jobs of a script) stays ignored.
        if (previous.sa_handler == SIG_IGN) ::sigaction(signal_number, &previous, nullptr);
    }
    // Past a file-size limit, writes then fail with EFBIG and take the normal error path.
    std::signal(SIGXFSZ, SIG_IGN);
    // Worker threads whose files the handler has just removed fail; their errors must not
    // end the process before the handler has removed everything and set the exit status.
    std::set_terminate([] {
        if (removing) wait_for_the_handler();
        std::abort();
    });
}

std::FILE* gzip_file(int descriptor, const char* mode, const std::string& name) {
    gzFile gz = ::gzdopen(descriptor, mode);
    if (!gz) {
        ::close(descriptor);
        throw IoError(name + ": cannot start gzip: " + std::strerror(errno));
    }
    ::gzbuffer(gz, 1 << 20);
    cookie_io_functions_t functions{};
    functions.read = [](void* cookie, char* buffer, std::size_t size) -> ssize_t {
        const int got =
            ::gzread(static_cast<gzFile>(cookie), buffer, static_cast<unsigned>(std::min<std::size_t>(size, 1u << 30)));
        int code = Z_OK;
        if (got < 0 && (::gzerror(static_cast<gzFile>(cookie), &code), code != Z_ERRNO)) errno = EBADMSG;  // corrupt
        return got;
    };
    functions.write = [](void* cookie, const char* buffer, std::size_t size) -> ssize_t {
        const int written = ::gzwrite(static_cast<gzFile>(cookie), buffer,
                                      static_cast<unsigned>(std::min<std::size_t>(size, 1u << 30)));
        return written > 0 ? written : -1;
    };
    functions.close = [](void* cookie) { return ::gzclose(static_cast<gzFile>(cookie)) == Z_OK ? 0 : -1; };
    std::FILE* file = ::fopencookie(gz, mode[0] == 'r' ? "rb" : "wb", functions);
    if (!file) {
        ::gzclose(gz);
        throw IoError(name + ": cannot start gzip: " + std::strerror(errno));
    }
    return file;
}

bool gzip_name(const std::string& path) {
    return path.size() > 3 &&
           (path.compare(path.size() - 3, 3, ".gz") == 0 || path.compare(path.size() - 3, 3, ".GZ") == 0);
}

void finish_signal_cleanup() {
    if (removing) wait_for_the_handler();
}

OutputFile::OutputFile(const std::string& path) : path_(path) {
    open();
    if (!gzip_name(path) || !file_) return;
    const int copy = ::fcntl(::fileno(file_), F_DUPFD_CLOEXEC, 0);
    std::fclose(file_);
    file_ = nullptr;
    try {
        if (copy < 0) throw IoError(path + ": cannot open for writing: " + std::strerror(errno));
        file_ = gzip_file(copy, "wb1", path);
    } catch (...) {
        if (!temporary_.empty()) ::unlink(temporary_.c_str());
        unregister_temporary(slot_);
        slot_ = -1;
        throw;
    }
}

void OutputFile::open() {
    const std::string& path = path_;
    if (path == "-") {
        file_ = stdout;
        return;
    }
    // Our own descriptors are written through a copy, so that `>>` appends and a pipe streams.
    if (const int descriptor = descriptor_of_path(path); descriptor >= 0) {
        const int copy = ::dup(descriptor);
        file_ = copy >= 0 ? ::fdopen(copy, "wb") : nullptr;
        if (!file_) {
            if (copy >= 0) ::close(copy);
            throw IoError(path + ": cannot open for writing: " + std::strerror(errno));
        }
        return;
    }
    target_ = resolve_output(path).file;
    if (target_.empty()) {
        file_ = std::fopen(path.c_str(), "wb");
        if (!file_) throw IoError(path + ": cannot open for writing: " + std::strerror(errno));
        return;
    }
    struct stat replaced {};
    const bool replaces = ::stat(target_.c_str(), &replaced) == 0;
    int descriptor = -1;
    temporary_ = create_exclusive(target_ + ".tmp-", "", 0666, descriptor);
    if (replaces) ::fchmod(descriptor, replaced.st_mode & 07777);
    slot_ = register_temporary(temporary_, false);
    file_ = ::fdopen(descriptor, "wb");
    if (!file_) {
        ::close(descriptor);
        ::unlink(temporary_.c_str());
        unregister_temporary(slot_);
        throw IoError(path + ": cannot create: " + std::strerror(errno));
    }
}

OutputFile::~OutputFile() {
    if (file_ && file_ != stdout) {
        std::fclose(file_);
        if (!temporary_.empty()) ::unlink(temporary_.c_str());
    }
    unregister_temporary(slot_);
}

void OutputFile::write(const void* data, std::size_t size) {
    if (std::fwrite(data, 1, size, file_) != size)
        throw IoError(display_name(path_) + ": write error: " + std::strerror(errno));
}

void OutputFile::commit() {
    const std::string name = display_name(path_);
    if (std::fflush(file_) != 0) throw IoError(name + ": write error: " + std::strerror(errno));
    if (file_ == stdout) return;
    const int closed = std::fclose(file_);
    file_ = nullptr;
    if (temporary_.empty()) {
        if (closed != 0) throw IoError(name + ": write error: " + std::strerror(errno));
        return;
    }
    const bool renamed = closed == 0 && std::rename(temporary_.c_str(), target_.c_str()) == 0;
    const std::string reason = std::strerror(errno);
    if (!renamed) ::unlink(temporary_.c_str());
    // Only now: a signal before the rename must still remove the temporary.
    unregister_temporary(slot_);
    slot_ = -1;
    if (!renamed) throw IoError(name + ": cannot finish the output: " + reason);
}

TemporaryFile::TemporaryFile(const std::string& directory, const std::string& prefix, const std::string& suffix) {
    int descriptor = -1;
    path_ = create_exclusive(directory + "/" + prefix, suffix, 0600, descriptor);
    ::close(descriptor);
    slot_ = register_temporary(path_, false);
}

TemporaryFile::~TemporaryFile() {
    ::unlink(path_.c_str());
    unregister_temporary(slot_);
}

TemporaryDirectory::TemporaryDirectory(const std::string& parent, const std::string& prefix) {
    std::string pattern = parent + "/" + prefix + "XXXXXX";
    std::vector<char> buffer(pattern.begin(), pattern.end());
    buffer.push_back('\0');
    if (!::mkdtemp(buffer.data()))
        throw IoError(pattern + ": cannot create a temporary directory: " + std::strerror(errno));
    path_ = buffer.data();
    slot_ = register_temporary(path_, true);
}

TemporaryDirectory::~TemporaryDirectory() {
    if (slot_ == -2) return;
    // Registered until gone: a signal during a long removal finishes it.
    remove_tree(AT_FDCWD, path_.c_str(), 0);
    unregister_temporary(slot_);
}

void TemporaryDirectory::keep() {
    unregister_temporary(slot_);
    slot_ = -2;
}

std::string temporary_directory(const std::string& chosen) {
    if (!chosen.empty()) return chosen;
    const char* tmp = std::getenv("TMPDIR");
    return tmp && *tmp ? tmp : "/tmp";
}

bool is_rereadable(const std::string& path) {
    struct stat status {};
    return path != "-" && ::stat(path.c_str(), &status) == 0 && S_ISREG(status.st_mode);
}

void spool_input(const std::string& source, const std::string& destination) {
    const std::string source_name = source == "-" ? std::string("<stdin>") : source;
    std::FILE* in = source == "-" ? stdin : std::fopen(source.c_str(), "rb");
    if (!in) throw IoError(source_name + ": cannot open: " + std::strerror(errno));
    const int descriptor = ::open(destination.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_NOFOLLOW | O_CLOEXEC, 0600);
    std::FILE* out = descriptor >= 0 ? ::fdopen(descriptor, "wb") : nullptr;
    if (!out) {
        const std::string reason = std::strerror(errno);
        if (descriptor >= 0) ::close(descriptor);
        if (in != stdin) std::fclose(in);
        throw IoError(destination + ": cannot open: " + reason);
    }
    std::vector<std::uint8_t> buffer(1u << 20);
    bool failed = false;
    for (std::size_t got; !failed && (got = std::fread(buffer.data(), 1, buffer.size(), in)) > 0;)
        failed = std::fwrite(buffer.data(), 1, got, out) != got;
    std::string reason = std::strerror(errno);
    const bool read_failed = std::ferror(in) != 0;
    if (in != stdin) std::fclose(in);
    if (read_failed) {
        std::fclose(out);
        throw IoError(source_name + ": read error: " + reason);
    }
    // A full disk may only show when the last buffer is written, at close.
    if (std::fclose(out) != 0 && !failed) {
        failed = true;
        reason = std::strerror(errno);
    }
    if (failed) throw IoError(destination + ": write error: " + reason);
}

}  // namespace gls
