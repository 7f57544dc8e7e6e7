// gls modules: the parts that need heavy libraries (PCL for the paper's point features,
// OpenVDB for out-of-core partitioning and the "8" test shape) live in shared modules loaded
// on first use. Linked into every program, those libraries alone cost 0.15-0.2 s of dynamic
// linking at each start (about 240k symbol relocations), which a run that never needs them
// would pay: `gls --version`, a small mesh in core, each call of a PLY pipeline.
#pragma once

namespace gls {

/// The address of function `symbol` in module `module` (file libgls-MODULE.so), loaded once.
/// Looked for in $GLS_MODULE_DIR if set (only there), else by the dynamic loader (the
/// program's run path: the build tree, an installed gls's lib/gls), else beside the running
/// program and in its ../lib/gls. Throws gls::IoError naming the module, what it is `for_what`,
/// where it was looked for and why it did not load. Thread-safe.
void* module_function(const char* module, const char* symbol, const char* for_what);

}  // namespace gls
