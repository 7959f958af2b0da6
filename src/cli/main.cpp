// pinna — command line: a thin shell over the library stages.
//
// Exit status: 0 success (warnings allowed), 1 errors in the script,
// 2 usage error, 3 internal error.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#include <iostream>
#include <new>

#include "pinna/eval.hpp"

namespace {

constexpr int kExitOk = 0, kExitScript = 1, kExitUsage = 2, kExitInternal = 3;

struct CommonArgs {
  std::string file;
  std::vector<std::string> defines;
  bool brief = false;
};

bool collectDefines(const std::vector<std::string>& raw, pinna::EvalOptions& opts) {
  for (const std::string& d : raw) {
    pinna::Define def;
    if (!pinna::parseDefine(d, def)) {
      std::cerr << "pinna: error: -D expects name=value, got '" << d << "'\n";
      return false;
    }
    opts.defines.push_back(def);
  }
  return true;
}

int runCheck(const CommonArgs& args) {
  pinna::EvalOptions opts;
  if (!collectDefines(args.defines, opts)) return kExitUsage;
  pinna::Diagnostics diags;
  pinna::Scene scene = pinna::evaluateFile(args.file, opts, diags);
  std::cerr << (args.brief ? diags.formatBrief() : diags.format());
  if (diags.hasErrors()) {
    std::cerr << args.file << ": " << diags.errorCount() << " error"
              << (diags.errorCount() == 1 ? "" : "s") << "\n";
    return kExitScript;
  }
  size_t sweeps = 0;
  for (const pinna::Solid& s : scene.solids) sweeps += s.kind == pinna::Solid::Kind::Sweep;
  std::cout << args.file << ": ok: " << scene.params.size() << " params, " << scene.paths.size()
            << " paths, " << scene.sections.size() << " sections, " << sweeps << " sweeps, "
            << scene.parts.size() << " parts, " << scene.landmarks.size() << " landmarks, "
            << scene.exports.size() << " exports";
  if (diags.warningCount()) std::cout << ", " << diags.warningCount() << " warnings";
  std::cout << "\n";
  return kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    CLI::App app{"pinna: a procedural modeller of swept, joined, smoothed ears"};
    app.set_version_flag("--version", std::string("pinna ") + PINNA_VERSION);
    app.require_subcommand(1);

    CommonArgs check;
    CLI::App* cmdCheck = app.add_subcommand("check", "evaluate a script and report its problems");
    cmdCheck->add_option("file", check.file, "the .ear script")->required();
    cmdCheck->add_option("-D", check.defines, "override a param: -D name=value")
        ->allow_extra_args(false);
    cmdCheck->add_flag("--brief", check.brief,
                       "one line per diagnostic, LINE:COL: severity: message, without file name or source");

    try {
      app.parse(argc, argv);
    } catch (const CLI::CallForHelp& e) {
      return app.exit(e);
    } catch (const CLI::CallForVersion& e) {
      return app.exit(e);
    } catch (const CLI::ParseError& e) {
      app.exit(e);
      return kExitUsage;
    }
    if (*cmdCheck) return runCheck(check);
    return kExitUsage;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "pinna: internal error: out of memory\n");
    return kExitInternal;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pinna: internal error: %s\n", e.what());
    return kExitInternal;
  }
}
