#include "pinna/build.hpp"

#include <chrono>
#include <exception>
#include <functional>
#include <map>
#include <new>

#include "pinna/kernel.hpp"
#include "pinna/smooth.hpp"
#include "pinna/sweep.hpp"

namespace pinna {

namespace {

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

struct Built {
  Mesh mesh;
  bool crimped = false;
  bool joined = false;            // made by a join (not a user-made sweep)
};

class Builder {
 public:
  Builder(const Scene& s, const BuildOptions& o, Diagnostics& d, BuildTimings& t, const std::vector<int>& roots)
      : scene_(s), opts_(o), diags_(d), t_(t), uses_(s.solids.size(), 0) {
    for (const Solid& solid : s.solids)
      for (int in : solid.inputs) ++uses_[static_cast<size_t>(in)];
    for (int r : roots) ++uses_[static_cast<size_t>(r)];
  }

  bool build(int index, Built& out) {
    auto it = memo_.find(index);
    if (it != memo_.end()) {
      out = it->second;
      return true;
    }
    const Solid& s = scene_.solids[index];
    bool ok = false;
    try {
      ok = buildSolid(s, index, out);
    } catch (const std::bad_alloc&) {
      error(s, "out of memory while building this part");
    } catch (const std::exception& e) {
      error(s, std::string("internal error while building this part: ") + e.what());
    }
    // Keep a copy only of what is used again: meshes are large.
    if (ok && uses_[static_cast<size_t>(index)] > 1) memo_[index] = out;
    return ok;
  }

 private:
  // An error at the statement that made `s`, with the rule calls that led there.
  Diagnostic& error(const Solid& s, const std::string& msg, const std::string& hint = {}) {
    Diagnostic& d = diags_.error(s.range, msg, hint);
    d.notes.insert(d.notes.end(), s.trace.begin(), s.trace.end());
    return d;
  }

  static std::string label(const Solid& s) { return s.name.empty() ? std::string("this part") : "part '" + s.name + "'"; }

  bool buildSolid(const Solid& s, int index, Built& out) {
    switch (s.kind) {
      case Solid::Kind::Sweep: {
        auto t0 = Clock::now();
        PartMesh pm;
        SweepOptions so;
        so.strict = opts_.strict;
        bool ok = sweepSolid(scene_, index, so, diags_, pm);
        t_.sweep += msSince(t0);
        out.mesh = std::move(pm.mesh);
        out.crimped = pm.crimped;
        return ok;
      }
      case Solid::Kind::Transform: {
        if (!build(s.inputs[0], out)) return false;
        out.mesh = transformed(out.mesh, s.matrix);
        return true;
      }
      case Solid::Kind::Union:
      case Solid::Kind::Blend:
      case Solid::Kind::Difference: return join(s, out);
      case Solid::Kind::Smooth: {
        if (!build(s.inputs[0], out)) return false;
        if (opts_.quality == Quality::Preview) return true;
        auto t0 = Clock::now();
        Mesh smoothed;
        std::string err;
        SmoothOptions so;
        so.level = s.level;
        bool ok = smoothMesh(out.mesh, so, smoothed, err);
        t_.smooth += msSince(t0);
        if (!ok) {
          error(s, "smoothing failed: " + err);
          return false;
        }
        out.mesh = std::move(smoothed);
        return true;
      }
    }
    return false;
  }

  bool checkInput(const Solid& join, int input, const Built& b) {
    // A join's own output came from checked inputs through exact arithmetic;
    // CGAL throws if a crossing its rounding left matters to the next join.
    if (b.joined) return true;
    auto t0 = Clock::now();
    SolidProblem p = checkSolid(b.mesh);
    t_.check += msSince(t0);
    if (p == SolidProblem::None) return true;
    const Solid& in = scene_.solids[input];
    Diagnostic& d = error(in, label(in) + " cannot be joined: it is " + describe(p),
                                 p == SolidProblem::SelfIntersecting && b.crimped
                                     ? "it crimps (see the warning above): make its section smaller there, or bend its path more gently"
                                     : "");
    d.notes.push_back({Diagnostic::Severity::Note, join.range, "joined here", {}, {}});
    return false;
  }

  bool join(const Solid& s, Built& out) {
    std::vector<Built> inputs(s.inputs.size());
    for (size_t i = 0; i < s.inputs.size(); ++i)
      if (!build(s.inputs[i], inputs[i])) return false;
    for (size_t i = 0; i < s.inputs.size(); ++i)
      if (!checkInput(s, s.inputs[i], inputs[i])) return false;
    // Fold the inputs into one solid; every input must touch what is joined so far.
    bool cut = s.kind == Solid::Kind::Difference;
    std::vector<const Mesh*> meshes;
    for (const Built& b : inputs) meshes.push_back(&b.mesh);
    Built acc;
    std::vector<SeamSegment> ownSeam;
    JoinResult jr;
    auto t0 = Clock::now();
    bool ok = joinSolids(cut, meshes, acc.mesh, ownSeam, jr);
    t_.unite += msSince(t0);
    if (!ok) {
      error(s, std::string("cannot ") + (cut ? "cut away " : "join ") + label(scene_.solids[s.inputs[jr.failed]]) +
                   ": " + jr.error);
      return false;
    }
    for (size_t i = 1; i < inputs.size(); ++i) {
      const Solid& in = scene_.solids[s.inputs[i]];
      if (cut && !jr.touched[i]) {
        Diagnostic& d = error(in, label(in) + " does not cut the part it is taken from",
                              "move it until it crosses that part's surface");
        d.notes.push_back({Diagnostic::Severity::Note, s.range, "cut here", {}, {}});
        return false;
      }
      if (!cut && !jr.touched[i] && jr.separate[i]) {
        Diagnostic& d = error(in, label(in) + " does not touch the parts joined before it",
                              "move it until it overlaps them; a join of parts that do not meet is an error");
        d.notes.push_back({Diagnostic::Severity::Note, s.range, "joined here", {}, {}});
        return false;
      }
    }
    acc.joined = true;
    bool rounds = s.kind == Solid::Kind::Blend || (s.kind == Solid::Kind::Difference && s.radius > 0);
    if (rounds && opts_.quality == Quality::Final) {
      auto tBlend = Clock::now();
      BlendOptions bo;
      bo.radius = s.radius;
      std::string err;
      BlendStatus st = blendSeam(acc.mesh, ownSeam, bo, err);
      t_.blend += msSince(tBlend);
      if (st != BlendStatus::Ok) {
        std::string hint = st == BlendStatus::TooWide ? "use a smaller radius" : "";
        error(s, std::string("cannot ") + (s.kind == Solid::Kind::Blend ? "blend" : "round the cut") + " with radius " +
                     fmtMm(s.radius) + ": " + err,
              hint);
        return false;
      }
    }
    out = std::move(acc);
    return true;
  }

  static std::string fmtMm(double r) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g mm", r);
    return buf;
  }

  const Scene& scene_;
  const BuildOptions& opts_;
  Diagnostics& diags_;
  BuildTimings& t_;
  std::vector<int> uses_;  // how many joins, transforms and exports use each solid
  std::map<int, Built> memo_;
};

}  // namespace

std::vector<ExportNode> buildScene(const Scene& scene, const BuildOptions& opts, Diagnostics& diags,
                                   BuildTimings* timings) {
  std::vector<int> roots;
  for (const Export& e : scene.exports) roots.push_back(e.solid);
  if (roots.empty()) roots = scene.parts;
  BuildTimings local;
  Builder b(scene, opts, diags, timings ? *timings : local, roots);
  std::vector<ExportNode> nodes;
  std::map<std::string, int> seen;
  for (int r : roots) {
    Built built;
    if (!b.build(r, built)) return {};
    std::string name = scene.solids[r].name.empty() ? "part" : scene.solids[r].name;
    if (++seen[name] > 1) name += "." + std::to_string(seen[name]);
    built.mesh.partNames = built.mesh.partNames.empty() ? std::vector<std::string>{name} : built.mesh.partNames;
    nodes.push_back({name, std::move(built.mesh)});
  }
  return nodes;
}

}  // namespace pinna
