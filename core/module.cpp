// Loading gls's modules (see module.h).
#include "module.h"

#include <dlfcn.h>
#include <unistd.h>

#include <cstdlib>
#include <map>
#include <mutex>
#include <string>

#include "error.h"

namespace gls {
namespace {

// Directory of the running program, with a trailing slash ("" if unknown).
std::string program_directory() {
    std::string path(4096, '\0');
    const ssize_t length = ::readlink("/proc/self/exe", path.data(), path.size() - 1);
    if (length <= 0) return {};
    path.resize(static_cast<std::size_t>(length));
    return path.substr(0, path.rfind('/') + 1);
}

void* open_module(const std::string& file, std::string& tried) {
    const char* directory = std::getenv("GLS_MODULE_DIR");
    std::string candidates[4];
    int count = 0;
    if (directory && *directory) {
        candidates[count++] = std::string(directory) + "/" + file;
    } else {
        candidates[count++] = file;
        const std::string program = program_directory();
        if (!program.empty()) {
            candidates[count++] = program + "modules/" + file;
            candidates[count++] = program + "../lib/gls/" + file;
        }
#ifdef GLS_BUILD_MODULE_DIR
        // The build tree's, for its own programs: a sanitizer's dlopen does not see their run path.
        candidates[count++] = std::string(GLS_BUILD_MODULE_DIR) + "/" + file;
#endif
    }
    for (int i = 0; i < count; ++i) {
        if (void* handle = ::dlopen(candidates[i].c_str(), RTLD_NOW | RTLD_LOCAL)) return handle;
        const char* why = ::dlerror();
        tried += std::string(tried.empty() ? "" : "; ") + (why ? why : candidates[i].c_str());
    }
    return nullptr;
}

}  // namespace

void* module_function(const char* module, const char* symbol, const char* for_what) {
    static std::mutex mutex;
    static std::map<std::string, void*> handles;
    const std::lock_guard<std::mutex> lock(mutex);
    const std::string file = std::string("libgls-") + module + ".so";
    void*& handle = handles[file];
    std::string tried;
    if (!handle) handle = open_module(file, tried);
    if (!handle)
        throw IoError("cannot load " + file + ", gls's module for " + for_what + " (" + tried +
                      "); set GLS_MODULE_DIR to the directory that holds it");
    ::dlerror();
    void* function = ::dlsym(handle, symbol);
    if (!function) {
        const char* why = ::dlerror();
        throw IoError(file + " has no " + symbol + " (" + (why ? why : "") + "): it belongs to another version of gls");
    }
    return function;
}

}  // namespace gls
