// pinna — fault injection, a test-only switch.
//
// The environment variable PINNA_FAULT=STAGE:KIND makes the named stage fail
// as a library it calls would: `union:cgal` throws a CGAL exception in the
// union, `smooth:osd` reports an OpenSubdiv error, `encode:gltf` makes the
// glTF writer fail, `write:truncate` stops writing an output file half way
// as a full disk would, and `STAGE:alloc` throws std::bad_alloc at the start
// of STAGE (evaluate, sweep, check, union, blend, smooth, encode). The tests
// use it to prove that every failure becomes a diagnostic and leaves no
// broken file. Unset, it costs one getenv per stage.
#pragma once

#include <string_view>

namespace pinna {

/// True when PINNA_FAULT is exactly "stage:kind".
bool faultRequested(std::string_view stage, std::string_view kind);

/// Throws std::bad_alloc when PINNA_FAULT is "stage:alloc".
void injectAllocFault(std::string_view stage);

}  // namespace pinna
