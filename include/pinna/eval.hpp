// pinna — evaluation of a parsed script into a Scene.
//
// Consumes a Program (ast.hpp) or a file name; produces a Scene (scene.hpp).
// Resolves imports (with cycle detection), params and their `-D` overrides,
// units, rule calls, transforms and joins. Every problem is a diagnostic; the
// returned Scene is meaningful only when no error was reported.
#pragma once

#include <functional>
#include <map>
#include <string>
#include <vector>

#include "pinna/ast.hpp"
#include "pinna/diagnostics.hpp"
#include "pinna/scene.hpp"

namespace pinna {

constexpr int kMaxImportDepth = 16;
constexpr int kMaxRuleDepth = 64;
constexpr int kMaxRuleExpansions = 10000;

/// `-D name=value` from the command line.
struct Define {
  std::string name;
  std::string value;
};

struct EvalOptions {
  std::vector<Define> defines;
  /// Reads a file; returns false and sets `error` when it cannot. Defaults to the
  /// file system. Tests replace it to evaluate scripts held in memory.
  std::function<bool(const std::string& path, std::string& text, std::string& error)> readFile;
};

/// Reads, parses and evaluates the script at `path`.
Scene evaluateFile(const std::string& path, const EvalOptions& opts, Diagnostics& diags);

/// Evaluates an already loaded script; imports are read relative to its path.
Scene evaluateSource(const std::string& path, const std::string& text, const EvalOptions& opts,
                     Diagnostics& diags);

/// The scene's point landmarks by name, where the first export puts its part:
/// through the `mirror`, `translate`, `rotate` and `scale` (and `smooth`) that
/// wrap it, so the left ear's landmarks are mirrored with it. What a built
/// file carries and what `pinna measure` reads.
std::map<std::string, Vec3> placedLandmarks(const Scene& scene);

/// Parses "name=value" into a Define; false if there is no '=' or no name.
bool parseDefine(const std::string& arg, Define& out);

}  // namespace pinna
