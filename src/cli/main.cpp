// pinna — command line: a thin shell over the library stages.
//
// Exit status: 0 success (warnings allowed), 1 errors in the script,
// 2 usage error, 3 internal error.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <map>
#include <iostream>
#include <new>
#include <unistd.h>

#include "pinna/build.hpp"
#include "pinna/eval.hpp"
#include "pinna/export.hpp"
#include "pinna/fit.hpp"
#include "pinna/measure.hpp"
#include "pinna/render.hpp"
#include "pinna/sample.hpp"

namespace {

constexpr int kExitOk = 0, kExitScript = 1, kExitUsage = 2, kExitInternal = 3;

struct Args {
  std::string file, out;
  std::vector<std::string> files;  // render: more than one makes a contact sheet
  int columns = 0;
  std::vector<std::string> defines;
  bool brief = false, strict = false, timings = false, stats = false;
  std::string quality = "final";
  std::string view = "lateral", size = "800x800";
  int threads = 0;
  int count = 10;
  uint64_t seed = 1;
  bool json = false;
  bool noFit = false;
};

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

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

void report(const pinna::Diagnostics& diags, const Args& a) {
  std::cerr << (a.brief ? diags.formatBrief() : diags.format());
}

int failed(const pinna::Diagnostics& diags, const Args& a) {
  report(diags, a);
  std::cerr << a.file << ": " << diags.errorCount() << " error" << (diags.errorCount() == 1 ? "" : "s") << "\n";
  return diags.hasInternalErrors() ? kExitInternal : kExitScript;
}

int runCheck(const Args& a) {
  pinna::EvalOptions opts;
  if (!collectDefines(a.defines, opts)) return kExitUsage;
  pinna::Diagnostics diags;
  pinna::Scene scene = pinna::evaluateFile(a.file, opts, diags);
  if (diags.hasErrors()) return failed(diags, a);
  report(diags, a);
  size_t sweeps = 0;
  for (const pinna::Solid& s : scene.solids) sweeps += s.kind == pinna::Solid::Kind::Sweep;
  std::cout << a.file << ": ok: " << scene.params.size() << " params, " << scene.paths.size() << " paths, "
            << scene.sections.size() << " sections, " << sweeps << " sweeps, " << scene.parts.size()
            << " parts, " << scene.landmarks.size() << " landmarks, " << scene.exports.size() << " exports";
  if (diags.warningCount()) std::cout << ", " << diags.warningCount() << " warnings";
  std::cout << "\n";
  return kExitOk;
}

bool qualityFromName(const std::string& name, pinna::Quality& q) {
  if (name == "final") q = pinna::Quality::Final;
  else if (name == "preview") q = pinna::Quality::Preview;
  else return false;
  return true;
}

// Reads the options a build takes from the command line; false (after
// saying why) on a usage error.
bool buildArgs(const Args& a, pinna::EvalOptions& opts, pinna::BuildOptions& bo) {
  if (!collectDefines(a.defines, opts)) return false;
  if (!qualityFromName(a.quality, bo.quality)) {
    std::cerr << "pinna: error: unknown quality '" << a.quality << "': use preview or final\n";
    return false;
  }
  bo.strict = a.strict;
  if (a.threads < 0) {
    std::cerr << "pinna: error: --threads expects 0 (one per core) or more, got " << a.threads << "\n";
    return false;
  }
  bo.threads = a.threads;
  return true;
}

// Evaluates and builds a script; false (after reporting) on errors. With
// `built`, a fit's build of the same params (empty or not), its output and
// what it reported are taken instead of building again.
bool buildFile(const Args& a, const pinna::EvalOptions& opts, const pinna::BuildOptions& bo,
               pinna::Diagnostics& diags, std::vector<pinna::ExportNode>& nodes, double& tEval,
               pinna::BuildTimings& t, pinna::SourceRange* exportAt = nullptr,
               std::map<std::string, pinna::Vec3>* landmarks = nullptr, pinna::FitResult* built = nullptr) {
  auto t0 = Clock::now();
  pinna::Scene scene;
  pinna::Diagnostics again;  // the fit's build said it all once already
  pinna::Diagnostics& evalDiags = built ? again : diags;
  try {
    scene = pinna::evaluateFile(a.file, opts, evalDiags);
  } catch (const std::bad_alloc&) {
    // Statements catch their own; this is the reading and parsing.
    evalDiags.internalError({}, "out of memory in the parse stage of " + a.file);
  }
  tEval = msSince(t0);
  if (again.hasErrors()) diags.append(again);
  if (diags.hasErrors()) return false;
  if (exportAt && !scene.exports.empty()) *exportAt = scene.exports.front().range;
  if (landmarks) *landmarks = pinna::placedLandmarks(scene);
  if (built) {
    diags.append(built->diags);
    t = built->timings;
    nodes = std::move(built->nodes);
  } else {
    nodes = pinna::buildScene(scene, bo, diags, &t);
  }
  if (diags.hasErrors()) return false;
  if (nodes.empty()) {
    pinna::SourceRange none;
    diags.error(none, "the script makes no part to write", "declare a part, or export one");
    return false;
  }
  return true;
}

// When -D sets params named like CIPIC measures, fits them so the built
// surface measures as asked (preview builds), and replaces those -D values
// with the fitted ones. False (after reporting) if a fitting build failed.
bool fitDefines(const Args& a, pinna::EvalOptions& opts, std::map<int, double>& targets, bool& fitted,
                pinna::FitResult& fit, int& exitOnError) {
  fitted = false;
  if (a.noFit) return true;
  pinna::Diagnostics probe;
  pinna::Scene scene = pinna::evaluateFile(a.file, opts, probe);
  if (probe.hasErrors()) return true;  // the build reports it
  targets = pinna::measureTargets(scene);
  if (targets.empty()) return true;
  pinna::EvalOptions base = opts;
  base.defines.clear();
  for (const pinna::Define& d : opts.defines) {
    bool target = false;
    for (const auto& [i, v] : targets) target = target || d.name == pinna::kMeasureNames[static_cast<size_t>(i)];
    if (!target) base.defines.push_back(d);
  }
  pinna::Diagnostics diags;
  pinna::FitOptions fo;
  fo.threads = a.threads;
  fo.quality = a.quality == "preview" ? pinna::Quality::Preview : pinna::Quality::Final;
  if (!pinna::fitToMeasures(a.file, base, targets, fo, fit, diags)) {
    report(diags, a);
    std::cerr << a.file << ": error: cannot fit the measures asked for: a fitting build failed\n";
    exitOnError = diags.hasInternalErrors() ? kExitInternal : kExitScript;
    return false;
  }
  opts.defines = base.defines;
  opts.defines.insert(opts.defines.end(), fit.defines.begin(), fit.defines.end());
  fitted = true;
  return true;
}

// A script built as the command line asks: measure params fitted, then built.
struct ScriptBuild {
  std::map<int, double> targets;
  pinna::FitResult fit;
  bool fitted = false;
  pinna::Diagnostics diags;
  pinna::ExportModel model;
  double tEval = 0;
  pinna::BuildTimings timings;
  pinna::SourceRange exportAt;
};

// -1 when built, else the exit status (after reporting).
int buildScript(const Args& a, ScriptBuild& b) {
  pinna::EvalOptions opts;
  pinna::BuildOptions bo;
  if (!buildArgs(a, opts, bo)) return kExitUsage;
  int exitStatus = kExitScript;
  if (!fitDefines(a, opts, b.targets, b.fitted, b.fit, exitStatus)) return exitStatus;
  // The fit ends on a build of the params it hands out; a strict build
  // (which the fit's are not) is built again.
  const bool reuse = b.fitted && !b.fit.nodes.empty() && !bo.strict;
  if (!buildFile(a, opts, bo, b.diags, b.model.nodes, b.tEval, b.timings, &b.exportAt, &b.model.landmarks,
                 reuse ? &b.fit : nullptr))
    return failed(b.diags, a);
  return -1;
}

// Prints what was asked, what the surface measures, and the param that made it.
void reportFit(const std::map<int, double>& targets, const pinna::FitResult& fit, const pinna::Measurement& final) {
  std::printf("fitted to the surface in %d preview build%s", fit.builds, fit.builds == 1 ? "" : "s");
  if (fit.finalBuilds) std::printf(" and %d final build%s", fit.finalBuilds, fit.finalBuilds == 1 ? "" : "s");
  std::printf("%s:\n", fit.converged ? "" : " (not converged: the closest reached)");
  if (fit.homeward > 0)
    std::printf("  the asked values do not build: the fit went %s toward the script's own values to find params that do\n",
                fit.homeward < 1 ? "halfway" : "all the way");
  for (const auto& [i, want] : targets) {
    const auto& got = final.value[static_cast<size_t>(i)];
    std::string param;
    for (const pinna::Define& d : fit.defines)
      if (d.name == pinna::kMeasureNames[static_cast<size_t>(i)]) param = d.value;
    if (got)
      std::printf("  %-7s asked %7.2f, measures %7.2f %s (param %s)\n", pinna::kMeasureNames[static_cast<size_t>(i)],
                  want, *got, pinna::measureUnit(i), param.c_str());
    else
      std::printf("  %-7s asked %7.2f %s: not measured yet, so set as given\n",
                  pinna::kMeasureNames[static_cast<size_t>(i)], want, pinna::measureUnit(i));
  }
}

int runBuild(const Args& a) {
  pinna::Format format;
  if (!pinna::formatFromPath(a.out, format)) {
    std::cerr << "pinna: error: cannot tell the format of '" << a.out
              << "': use .glb, .gltf, .stl, .obj or .ply\n";
    return kExitUsage;
  }
  auto start = Clock::now();
  ScriptBuild b;
  if (int st = buildScript(a, b); st >= 0) return st;
  pinna::Diagnostics& diags = b.diags;
  pinna::ExportModel& model = b.model;
  const pinna::BuildTimings& t = b.timings;
  const double tEval = b.tEval;
  const pinna::SourceRange& exportAt = b.exportAt;
  if (b.fitted) {
    pinna::Mesh all;
    for (const pinna::ExportNode& n : model.nodes) all.append(n.mesh);
    pinna::Measurement final;
    std::string err;
    if (pinna::measurePinna(all, model.landmarks, final, err)) reportFit(b.targets, b.fit, final);
  }
  auto t2 = Clock::now();
  std::string bytes;
  try {
    bytes = pinna::encodeModel(model, format);
  } catch (const std::bad_alloc&) {
    diags.internalError(exportAt, "internal error in the encode stage: out of memory");
  } catch (const std::exception& e) {
    diags.internalError(exportAt, std::string("internal error in the encode stage: ") + e.what(),
                        "this is a fault in pinna, not in the script: please report it");
  }
  if (diags.hasErrors()) return failed(diags, a);
  double tEncode = msSince(t2);
  auto t3 = Clock::now();
  std::string err;
  if (!pinna::writeFileAtomic(a.out, bytes, err)) {
    report(diags, a);
    std::cerr << "pinna: error: cannot write '" << a.out << "': " << err << "\n";
    return kExitScript;
  }
  double tWrite = msSince(t3);
  report(diags, a);
  size_t verts = 0, tris = 0;
  for (const pinna::ExportNode& n : model.nodes) {
    verts += n.mesh.positions.size();
    for (int32_t s : n.mesh.faceSizes) tris += static_cast<size_t>(s - 2);
  }
  std::printf("wrote %s: %zu part%s, %zu vertices, %zu triangles, %.0f ms\n", a.out.c_str(), model.nodes.size(),
              model.nodes.size() == 1 ? "" : "s", verts, tris, msSince(start));
  if (a.timings) {
    std::printf("  evaluate %8.1f ms\n  sweep    %8.1f ms\n  check    %8.1f ms\n  union    %8.1f ms\n"
                "  blend    %8.1f ms\n  smooth   %8.1f ms\n  encode   %8.1f ms\n  write    %8.1f ms\n",
                tEval, t.sweep, t.check, t.unite, t.blend, t.smooth, tEncode, tWrite);
  }
  if (a.stats) {
    for (const pinna::ExportNode& n : model.nodes) {
      pinna::MeshStats st = pinna::meshStats(n.mesh);
      pinna::DihedralStats dh = pinna::dihedralStats(n.mesh);
      std::printf("  %s: %s, %s, %zu component%s, volume %.1f mm^3, area %.1f mm^2\n", n.name.c_str(),
                  st.closed() ? "closed" : "open", st.manifold() ? "manifold" : "not manifold", st.components,
                  st.components == 1 ? "" : "s", st.volume, st.area);
      std::printf("  %s: dihedral angles over %zu edges: mean %.2f, p99 %.2f, p99.9 %.2f, max %.2f deg\n",
                  n.name.c_str(), dh.edges, dh.mean, dh.p99, dh.p999, dh.max);
      if (dh.creaseEdges)
        std::printf("  %s: %zu crease edges (left out above), largest angle %.2f deg\n", n.name.c_str(),
                    dh.creaseEdges, dh.creaseMax);
    }
  }
  return kExitOk;
}

// What `render` and `measure` read: a script, built, or a glTF file, read
// as it is (the landmarks travel inside it). The other formats `build`
// writes carry no landmarks and are not read back: refused with a hint.
enum class Input { Script, Gltf, Refused };
Input inputOf(const std::string& file, const char* command) {
  pinna::Format format;
  if (!pinna::formatFromPath(file, format)) return Input::Script;
  if (format == pinna::Format::Glb || format == pinna::Format::Gltf) return Input::Gltf;
  std::cerr << file << ": error: pinna " << command << " reads an .ear script or a .glb/.gltf file\n"
            << "  hint: pinna reads back only the glTF it writes (an " << std::filesystem::path(file).extension().string()
            << " file carries no landmarks); give it the script, or the .glb built from it\n";
  return Input::Refused;
}

// A glTF file's mesh (and its landmarks), or the error said.
bool readGltfInput(const std::string& file, pinna::Mesh& mesh, std::map<std::string, pinna::Vec3>* landmarks) {
  std::string err;
  if (!std::ifstream(file)) err = "cannot read '" + file + "': no such file or not readable";
  else if (pinna::readGltf(file, mesh, err, landmarks)) return true;
  std::cerr << file << ": error: " << err << "\n";
  return false;
}

// The mesh of one script (built) or glTF file (read), for a picture.
int meshForPicture(const Args& a, pinna::Mesh& mesh) {
  switch (inputOf(a.file, "render")) {
    case Input::Refused: return kExitUsage;
    case Input::Gltf: return readGltfInput(a.file, mesh, nullptr) ? kExitOk : kExitScript;
    case Input::Script: break;
  }
  pinna::Diagnostics diags;
  pinna::EvalOptions opts;
  pinna::BuildOptions bo;
  if (!buildArgs(a, opts, bo)) return kExitUsage;
  std::vector<pinna::ExportNode> nodes;
  double tEval = 0;
  pinna::BuildTimings t;
  if (!buildFile(a, opts, bo, diags, nodes, tEval, t)) return failed(diags, a);
  for (const pinna::ExportNode& n : nodes) mesh.append(n.mesh);
  report(diags, a);
  return kExitOk;
}

int runRender(const Args& a) {
  pinna::RenderOptions ro;
  ro.threads = a.threads;
  if (!pinna::viewFromName(a.view, ro.view)) {
    std::cerr << "pinna: error: unknown view '" << a.view << "': use lateral, medial, front, top, three-quarter or back\n";
    return kExitUsage;
  }
  if (std::sscanf(a.size.c_str(), "%dx%d", &ro.width, &ro.height) != 2 || ro.width < pinna::kMinRenderSize ||
      ro.height < pinna::kMinRenderSize || ro.width > pinna::kMaxRenderSize || ro.height > pinna::kMaxRenderSize) {
    std::cerr << "pinna: error: --size expects WIDTHxHEIGHT from " << pinna::kMinRenderSize << " to " << pinna::kMaxRenderSize << ", got '" << a.size << "'\n";
    return kExitUsage;
  }
  const size_t n = a.files.size();
  int columns = a.columns > 0 ? a.columns : static_cast<int>(std::ceil(std::sqrt(static_cast<double>(n))));
  if (static_cast<int64_t>(ro.width) * std::min<int64_t>(columns, static_cast<int64_t>(n)) > pinna::kMaxRenderSize ||
      static_cast<int64_t>(ro.height) * static_cast<int64_t>((n + columns - 1) / columns) > pinna::kMaxRenderSize) {
    std::cerr << "pinna: error: a contact sheet of " << n << " pictures of " << a.size << " is larger than "
              << pinna::kMaxRenderSize << " pixels a side\n  hint: use a smaller --size or other --columns\n";
    return kExitUsage;
  }
  std::vector<pinna::Image> cells(n);
  std::vector<std::string> labels(n);
  for (size_t i = 0; i < n; ++i) {
    Args one = a;
    one.file = a.files[i];
    pinna::Mesh mesh;
    if (int rc = meshForPicture(one, mesh); rc != kExitOk) return rc;
    std::string err;
    // A left ear (a head block with an ear standing out toward +y) is drawn
    // from its own side; a shape out on one side only keeps the named view.
    pinna::EarSide es = pinna::earSide(mesh);
    ro.leftEar = es.kind == pinna::EarSide::BothSides && !es.right;
    if (!pinna::renderImage(mesh, ro, cells[i], err)) {
      std::cerr << "pinna: error: cannot render " << one.file << ": " << err << "\n";
      return kExitInternal;
    }
    if (n > 1) labels[i] = std::filesystem::path(one.file).stem().string();
  }
  pinna::Image picture = n == 1 ? std::move(cells[0]) : pinna::contactSheet(cells, labels, columns);
  std::string png, err;
  if (!pinna::encodePng(picture, png, err)) {
    std::cerr << "pinna: error: cannot render: " << err << "\n";
    return kExitInternal;
  }
  if (!pinna::writeFileAtomic(a.out, png, err)) {
    std::cerr << "pinna: error: cannot write '" << a.out << "': " << err << "\n";
    return kExitScript;
  }
  if (n == 1)
    std::printf("wrote %s: %dx%d, %s view\n", a.out.c_str(), picture.width, picture.height, a.view.c_str());
  else
    std::printf("wrote %s: %dx%d, %zu pictures, %s view\n", a.out.c_str(), picture.width, picture.height, n,
                a.view.c_str());
  return kExitOk;
}

int runMeasure(const Args& a) {
  pinna::Mesh mesh;
  std::map<std::string, pinna::Vec3> landmarks;
  const Input input = inputOf(a.file, "measure");
  if (input == Input::Refused) return kExitUsage;
  if (input == Input::Gltf) {
    if (!readGltfInput(a.file, mesh, &landmarks)) return kExitScript;
  } else {
    ScriptBuild b;
    if (int st = buildScript(a, b); st >= 0) return st;
    report(b.diags, a);
    landmarks = b.model.landmarks;
    for (const pinna::ExportNode& n : b.model.nodes) mesh.append(n.mesh);
  }
  pinna::Measurement m;
  std::string err;
  if (!pinna::measurePinna(mesh, landmarks, m, err)) {
    std::cerr << a.file << ": error: cannot measure: " << err << "\n";
    return kExitScript;
  }
  if (a.json) {
    std::printf("%s\n", pinna::measurementJson(m).c_str());
    return kExitOk;
  }
  std::printf("%s: %s ear\n", a.file.c_str(), m.right ? "right" : "left");
  static const char* what[] = {"cavum concha height", "cymba concha height", "cavum concha width", "fossa height",
                               "pinna height", "pinna width", "intertragal incisure width", "cavum concha depth",
                               "pinna rotation", "pinna flare"};
  for (int i = 0; i < pinna::kMeasureCount; ++i) {
    const auto& v = m.value[static_cast<size_t>(i)];
    if (v)
      std::printf("  %-7s %8.2f %-3s  %s\n", pinna::kMeasureNames[static_cast<size_t>(i)], *v, pinna::measureUnit(i),
                  what[i]);
    else
      std::printf("  %-7s %8s %-3s  %s: %s\n", pinna::kMeasureNames[static_cast<size_t>(i)], "-", "", what[i],
                  m.why[static_cast<size_t>(i)].c_str());
  }
  return kExitOk;
}

int runSample(const Args& a) {
  pinna::SampleOptions so;
  pinna::EvalOptions eo;
  if (!buildArgs(a, eo, so.build)) return kExitUsage;
  if (a.count < 1 || a.count > 9999) {
    std::cerr << "pinna: error: --count expects 1 to 9999, got " << a.count << "\n";
    return kExitUsage;
  }
  so.script = a.file;
  so.outDir = a.out;
  so.count = a.count;
  so.seed = a.seed;
  so.defines = eo.defines;
  so.fit = !a.noFit;
  const bool tty = isatty(2);
  int failedEars = 0;
  auto start = Clock::now();
  std::vector<pinna::SampledEar> ears;
  std::string err;
  bool ok = pinna::sampleEars(so, ears, err, [&](const pinna::SampledEar& ear, int done) {
    if (!ear.ok) {
      ++failedEars;
      if (tty) std::cerr << "\r\033[K";
      std::cerr << ear.name << ": not built (drawn";
      for (int i = 0; i < pinna::kMeasureCount; ++i)
        std::cerr << " " << pinna::kMeasureNames[static_cast<size_t>(i)] << "="
                  << pinna::measureValueText(i, ear.requested[static_cast<size_t>(i)]);
      std::cerr << "):\n" << ear.diagnostics;
    }
    char line[160];
    std::snprintf(line, sizeof line, "sample: %d/%d ears, %d failed, %.1f s", done, so.count, failedEars,
                  msSince(start) / 1000);
    if (tty) std::cerr << "\r\033[K" << line << std::flush;
    else std::cerr << line << " (" << ear.name << (ear.ok ? " built" : " failed") << ")\n";
  });
  if (tty) std::cerr << "\n";
  if (!ok) {
    std::cerr << err << "pinna: error: cannot sample: the script '" << a.file << "' must build\n";
    return kExitScript;
  }
  bool internal = false;
  std::string names;
  for (const pinna::SampledEar& e : ears) {
    if (e.ok) continue;
    internal = internal || e.internal;
    names += (names.empty() ? "" : ", ") + e.name;
  }
  std::printf("wrote %d of %d ears to %s in %.1f s\n", so.count - failedEars, so.count, a.out.c_str(),
              msSince(start) / 1000);
  if (failedEars) {
    std::printf("failed: %s\n", names.c_str());
    return internal ? kExitInternal : kExitScript;
  }
  return kExitOk;
}

// The options every command that builds a script takes.
void addBuildOptions(CLI::App* cmd, Args& a, const char* defineHelp = "override a param: -D name=value") {
  cmd->add_option("-D", a.defines, defineHelp)->allow_extra_args(false);
  cmd->add_option("--quality", a.quality, "final (default) or preview: no blend fairing, no subdivision");
  cmd->add_option("--threads", a.threads, "threads to use; 0 (default) = one per core; the output is the same");
  cmd->add_flag("--strict", a.strict, "treat crimping as an error");
}

// ... and those that also fit measure params.
void addFitOptions(CLI::App* cmd, Args& a) {
  addBuildOptions(cmd, a, "override a param: -D name=value; for a measure param (d5, theta1, ...) the measurement asked for");
  cmd->add_flag("--no-fit", a.noFit, "take -D values of measure params as they are, without fitting the surface to them");
}

}  // namespace

int main(int argc, char** argv) {
  try {
    CLI::App app{"pinna: a procedural modeller of swept, joined, smoothed ears"};
    app.set_version_flag("--version", std::string("pinna ") + PINNA_VERSION);
    app.require_subcommand(1);

    Args check, build, render;
    CLI::App* cmdCheck = app.add_subcommand("check", "evaluate a script and report its problems");
    cmdCheck->add_option("file", check.file, "the .ear script")->required();
    cmdCheck->add_option("-D", check.defines, "override a param: -D name=value")->allow_extra_args(false);
    cmdCheck->add_flag("--brief", check.brief,
                       "one line per diagnostic, LINE:COL: severity: message, without file name or source");

    CLI::App* cmdBuild = app.add_subcommand("build", "build a script into a .glb, .gltf, .stl, .obj or .ply file");
    cmdBuild->add_option("file", build.file, "the .ear script")->required();
    cmdBuild->add_option("-o,--output", build.out, "output file; its extension picks the format")->required();
    cmdBuild->add_flag("--timings", build.timings, "print the time of each stage");
    cmdBuild->add_flag("--stats", build.stats, "print closedness, volume and dihedral angles of each output mesh");
    addFitOptions(cmdBuild, build);

    CLI::App* cmdRender = app.add_subcommand("render", "render a preview picture of a script or a .glb/.gltf");
    cmdRender->add_option("files", render.files, "the .ear scripts or glTF files; more than one makes a contact sheet")
        ->required();
    cmdRender->add_option("--columns", render.columns, "columns of a contact sheet (default: about square)")
        ->check(CLI::Range(1, 64));
    cmdRender->add_option("-o,--output", render.out, "output .png")->required();
    cmdRender->add_option("--view", render.view, "lateral, medial, front, top, three-quarter or back");
    cmdRender->add_option("--size", render.size, "picture size WIDTHxHEIGHT (default 800x800)");
    addBuildOptions(cmdRender, render);

    Args measure;
    CLI::App* cmdMeasure = app.add_subcommand("measure", "the CIPIC pinna measurements of a script's ear or a .glb/.gltf");
    cmdMeasure->add_option("file", measure.file, "the .ear script or glTF file")->required();
    cmdMeasure->add_flag("--json", measure.json, "print one JSON object with the keys d1 ... d8, theta1, theta2");
    addFitOptions(cmdMeasure, measure);

    Args sample;
    CLI::App* cmdSample = app.add_subcommand("sample", "draw ears from the CIPIC population, build each into DIR");
    cmdSample->add_option("-o,--output", sample.out, "folder for ear-0001.glb, ear-0001.json, ...")->required();
    cmdSample->add_option("--count", sample.count, "how many ears (default 10)");
    cmdSample->add_option("--seed", sample.seed, "the sample's seed (default 1): the same seed, the same ears");
    cmdSample->add_option("--model", sample.file, "the ear script (default models/ear.ear)");
    addBuildOptions(cmdSample, sample, "override a param of every ear: -D name=value");
    cmdSample->add_flag("--no-fit", sample.noFit, "set the drawn measures as the script's params, without fitting (faster)");
    sample.file = "models/ear.ear";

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
    if (*cmdBuild) return runBuild(build);
    if (*cmdRender) return runRender(render);
    if (*cmdSample) return runSample(sample);
    if (*cmdMeasure) return runMeasure(measure);
    return kExitUsage;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "pinna: internal error: out of memory\n");
    return kExitInternal;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pinna: internal error: %s\n", e.what());
    return kExitInternal;
  }
}
