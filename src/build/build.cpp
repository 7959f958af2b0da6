#include "pinna/build.hpp"

#include <algorithm>
#include <chrono>
#include <exception>
#include <functional>
#include <map>
#include <memory>
#include <new>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include "pinna/fault.hpp"
#include "pinna/kernel.hpp"
#include "pinna/parallel.hpp"
#include "pinna/smooth.hpp"
#include "pinna/sweep.hpp"

namespace pinna {

namespace {

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

std::string withCommas(size_t n) {
  std::string s = std::to_string(n);
  for (int i = static_cast<int>(s.size()) - 3; i > 0; i -= 3) s.insert(static_cast<size_t>(i), ",");
  return s;
}

struct Built {
  Mesh mesh;
  bool crimped = false;
  bool joined = false;            // made by a join (not a user-made sweep)
  // The join's result before rounding, while `mesh` is still that result
  // rounded (no blend, smoothing or transform since): a later join starts
  // from it, so a chain of joins is rounded once.
  std::shared_ptr<const ExactSolid> exact;
};

class Builder {
 public:
  Builder(const Scene& s, const BuildOptions& o, Diagnostics& d, BuildTimings& t, const std::vector<int>& roots)
      : scene_(s), opts_(o), diags_(d), t_(t), uses_(s.solids.size(), 0), rounded_(s.solids.size(), 0) {
    threads_ = resolveThreads(opts_.threads);
    for (const Solid& solid : s.solids)
      for (int in : solid.inputs) {
        ++uses_[static_cast<size_t>(in)];
        if (!isJoin(solid)) rounded_[static_cast<size_t>(in)] = 1;
      }
    for (int r : roots) {
      ++uses_[static_cast<size_t>(r)];
      rounded_[static_cast<size_t>(r)] = 1;
    }
  }

  /// A builder for one input of a join that `parent` builds side by side
  /// with its other inputs: it reads the parent's sweeps and memo (which do
  /// not change meanwhile) and keeps its own diagnostics, timings and memo.
  Builder(const Builder& parent, Diagnostics& d, BuildTimings& t)
      : scene_(parent.scene_),
        opts_(parent.opts_),
        diags_(d),
        t_(t),
        uses_(parent.uses_),
        rounded_(parent.rounded_),
        parent_(&parent) {}

  /// Sweeps every sweep the roots use, on the build's threads, before the
  /// joins need them. False (after reporting) if any failed.
  bool sweepAllUsed(const std::vector<int>& roots) {
    std::vector<char> used(scene_.solids.size(), 0);
    for (int r : roots) used[static_cast<size_t>(r)] = 1;
    for (size_t i = scene_.solids.size(); i-- > 0;)
      if (used[i])
        for (int in : scene_.solids[i].inputs) used[static_cast<size_t>(in)] = 1;
    std::vector<int> sweeps;
    size_t points = 0;
    for (size_t i = 0; i < used.size(); ++i) {
      const Solid& s = scene_.solids[i];
      if (!used[i] || s.kind != Solid::Kind::Sweep) continue;
      sweeps.push_back(static_cast<int>(i));
      points += std::min(sweepPointCount(s), kMaxSweepPoints + 1);
      if (points > kMaxScenePoints) {
        error(s, "the build would sweep more than " + withCommas(kMaxScenePoints) +
                     " points in all; this part passes the limit",
              "lower 'samples' or 'between' of its sweeps, or make fewer parts");
        return false;
      }
    }
    std::vector<Built> made(sweeps.size());
    std::vector<Diagnostics> said(sweeps.size());
    std::vector<double> ms(sweeps.size(), 0.0);
    std::vector<char> ok(sweeps.size(), 0);
    parallelFor(sweeps.size(), threads_, [&](size_t k) {
      const Solid& s = scene_.solids[static_cast<size_t>(sweeps[k])];
      ok[k] = stage(s, "sweep", ms[k], said[k], [&] {
        PartMesh pm;
        SweepOptions so;
        so.strict = opts_.strict;
        bool good = sweepSolid(scene_, sweeps[k], so, said[k], pm);
        made[k].mesh = std::move(pm.mesh);
        made[k].crimped = pm.crimped;
        return good;
      });
    });
    bool all = true;
    for (size_t k = 0; k < sweeps.size(); ++k) {
      diags_.append(said[k]);
      t_.sweep += ms[k];
      all = all && ok[k];
      if (ok[k]) swept_[sweeps[k]] = std::move(made[k]);
    }
    return all;
  }

  bool build(int index, Built& out) {
    if (const Built* done = memoized(index)) {
      out = *done;
      return true;
    }
    const Solid& s = scene_.solids[index];
    bool ok = buildSolid(s, index, out);
    // Keep a copy only of what is used again: meshes are large.
    if (ok && s.kind != Solid::Kind::Sweep && uses_[static_cast<size_t>(index)] > 1) memo_[index] = out;
    return ok;
  }

 private:
  // An error at the statement that made `s`, with the rule calls that led there.
  Diagnostic& error(const Solid& s, const std::string& msg, const std::string& hint = {}) {
    Diagnostic& d = diags_.error(s.range, msg, hint);
    d.notes.insert(d.notes.end(), s.trace.begin(), s.trace.end());
    return d;
  }

  // Runs one stage of the build of `s`, timed into `ms`: whatever a library
  // throws (CGAL, OpenSubdiv, or std::bad_alloc) becomes an internal error
  // naming the stage and the statement, reported into `sink`.
  template <typename Fn>
  bool stage(const Solid& s, const char* name, double& ms, Diagnostics& sink, Fn fn) {
    auto t0 = Clock::now();
    bool ok = false;
    std::string what;
    try {
      injectAllocFault(name);
      ok = fn();
    } catch (const std::bad_alloc&) {
      what = "out of memory";
    } catch (const std::exception& e) {
      what = e.what();
      while (!what.empty() && (what.back() == '\n' || what.back() == ' ')) what.pop_back();
      if (what.empty()) what = "an exception without a message";
    } catch (...) {
      what = "an unknown exception";
    }
    ms += msSince(t0);
    if (!what.empty()) {
      for (char& c : what)
        if (c == '\n') c = ' ';  // CGAL's messages run over several lines
      Diagnostic& d = sink.internalError(s.range, "internal error in the " + std::string(name) + " stage of " +
                                                      label(s) + ": " + what,
                                          "this is a fault in pinna, not in the script: please report it");
      d.notes.insert(d.notes.end(), s.trace.begin(), s.trace.end());
      return false;
    }
    return ok;
  }

  template <typename Fn>
  bool stage(const Solid& s, const char* name, double& ms, Fn fn) {
    return stage(s, name, ms, diags_, fn);
  }

  void internal(const Solid& s, const std::string& msg) {
    Diagnostic& d = diags_.internalError(s.range, msg, "this is a fault in pinna, not in the script: please report it");
    d.notes.insert(d.notes.end(), s.trace.begin(), s.trace.end());
  }

  static std::string label(const Solid& s) { return s.name.empty() ? std::string("this part") : "part '" + s.name + "'"; }

  bool buildSolid(const Solid& s, int index, Built& out) {
    switch (s.kind) {
      case Solid::Kind::Sweep: {
        const std::map<int, Built>& swept = root().swept_;
        auto it = swept.find(index);
        if (it == swept.end()) return false;  // its failure was reported
        out = it->second;
        return true;
      }
      case Solid::Kind::Transform: {
        if (!build(s.inputs[0], out)) return false;
        out.mesh = transformed(out.mesh, s.matrix);
        out.exact.reset();
        return true;
      }
      case Solid::Kind::Union:
      case Solid::Kind::Blend:
      case Solid::Kind::Difference: return join(s, index, out);
      case Solid::Kind::Smooth: {
        if (!build(s.inputs[0], out)) return false;
        if (opts_.quality == Quality::Preview) return true;
        size_t faces = out.mesh.faceSizes.size() << (2 * s.level);
        if (faces > kMaxSmoothFaces) {
          error(s, "smoothing to level " + std::to_string(s.level) + " would make " + withCommas(faces) +
                       " faces; a build may make at most " + withCommas(kMaxSmoothFaces),
                "use a lower level");
          return false;
        }
        // The joins' exact arithmetic is done with; what it freed goes back to
        // the system before the refiner, the largest allocation of a build.
        out.exact.reset();
#if defined(__GLIBC__)
        malloc_trim(0);
#endif
        Mesh smoothed;
        std::string err;
        bool ok = stage(s, "smooth", t_.smooth, [&] {
          SmoothOptions so;
          so.level = s.level;
          if (smoothMesh(out.mesh, so, smoothed, err)) return true;
          // Its input is a checked closed solid, so a refusal is pinna's fault.
          internal(s, "internal error in the smooth stage of " + label(s) + ": OpenSubdiv: " + err);
          return false;
        });
        if (!ok) return false;
        out.mesh = std::move(smoothed);
        return true;
      }
    }
    return false;
  }

  // Checks every input of a join that did not come out of another join, on
  // the build's threads; reports the first problem in input order.
  bool checkInputs(const Solid& join, const std::vector<Built>& inputs) {
    std::vector<SolidProblem> problems(inputs.size(), SolidProblem::None);
    std::vector<Diagnostics> said(inputs.size());
    std::vector<double> ms(inputs.size(), 0.0);
    std::vector<char> ok(inputs.size(), 1);
    parallelFor(inputs.size(), threads_, [&](size_t i) {
      // A join's own output came from checked inputs through exact arithmetic;
      // CGAL throws if a crossing its rounding left matters to the next join
      // (joinSolids asks it to look for one only in such inputs).
      if (inputs[i].joined) return;
      ok[i] = stage(scene_.solids[static_cast<size_t>(join.inputs[i])], "check", ms[i], said[i], [&] {
        problems[i] = checkSolid(inputs[i].mesh);
        return true;
      });
    });
    for (size_t i = 0; i < inputs.size(); ++i) {
      t_.check += ms[i];
      diags_.append(said[i]);
      if (!ok[i]) return false;
      if (!reportProblem(join, join.inputs[i], inputs[i], problems[i])) return false;
    }
    return true;
  }

  bool reportProblem(const Solid& join, int input, const Built& b, SolidProblem p) {
    if (p == SolidProblem::None) return true;
    const Solid& in = scene_.solids[input];
    Diagnostic& d = error(in, label(in) + " cannot be joined: it is " + describe(p),
                                 p == SolidProblem::SelfIntersecting && b.crimped
                                     ? "it crimps (see the warning above): make its section smaller there, or bend its path more gently"
                                     : "");
    d.notes.push_back({Diagnostic::Severity::Note, join.range, "joined here", {}, {}});
    return false;
  }

  const Builder& root() const { return parent_ ? parent_->root() : *this; }

  const Built* memoized(int index) const {
    auto it = memo_.find(index);
    if (it != memo_.end()) return &it->second;
    return parent_ ? parent_->memoized(index) : nullptr;
  }

  // Whether building `index` runs a join (its own or one under it).
  bool joinsBelow(int index) const {
    const Solid& s = scene_.solids[static_cast<size_t>(index)];
    switch (s.kind) {
      case Solid::Kind::Sweep: return false;
      case Solid::Kind::Transform:
      case Solid::Kind::Smooth: return joinsBelow(s.inputs[0]);
      default: return true;
    }
  }

  // Builds a join's inputs: side by side on the build's threads when two or
  // more of them run joins not built yet, each into its own diagnostics and
  // timings, which are then taken in input order up to the first failure:
  // what a build in input order would have reported, and the same meshes.
  bool buildInputs(const Solid& s, std::vector<Built>& inputs) {
    const size_t n = s.inputs.size();
    size_t joins = 0;
    for (int in : s.inputs) joins += !memoized(in) && joinsBelow(in);
    if (threads_ < 2 || joins < 2) {
      for (size_t i = 0; i < n; ++i)
        if (!build(s.inputs[i], inputs[i])) return false;
      return true;
    }
    std::vector<Diagnostics> said(n);
    std::vector<BuildTimings> times(n);
    std::vector<std::unique_ptr<Builder>> each;
    for (size_t i = 0; i < n; ++i) each.push_back(std::make_unique<Builder>(*this, said[i], times[i]));
    std::vector<char> ok(n, 0);
    parallelFor(n, threads_, [&](size_t i) {
      try {
        ok[i] = each[i]->build(s.inputs[i], inputs[i]);
      } catch (const std::bad_alloc&) {
        each[i]->internal(scene_.solids[static_cast<size_t>(s.inputs[i])], "out of memory while building this part");
      }
    });
    bool all = true;
    for (size_t i = 0; i < n && all; ++i) {
      diags_.append(said[i]);
      t_ += times[i];
      all = ok[i];
    }
    for (auto& b : each) memo_.insert(std::make_move_iterator(b->memo_.begin()), std::make_move_iterator(b->memo_.end()));
    return all;
  }

  static bool isJoin(const Solid& s) {
    return s.kind == Solid::Kind::Union || s.kind == Solid::Kind::Blend || s.kind == Solid::Kind::Difference;
  }

  bool join(const Solid& s, int index, Built& out) {
    std::vector<Built> inputs(s.inputs.size());
    if (!buildInputs(s, inputs)) return false;
    if (!checkInputs(s, inputs)) return false;
    // Fold the inputs into one solid; every input must touch what is joined so far.
    bool cut = s.kind == Solid::Kind::Difference;
    std::vector<const Mesh*> meshes;
    std::vector<bool> checked;  // by checkInputs: all but joins' own outputs
    std::vector<const ExactSolid*> exact;
    for (const Built& b : inputs) {
      meshes.push_back(&b.mesh);
      checked.push_back(!b.joined);
      exact.push_back(b.exact.get());
    }
    Built acc;
    std::vector<SeamSegment> ownSeam;
    JoinResult jr;
    bool rounds = s.kind == Solid::Kind::Blend || (s.kind == Solid::Kind::Difference && s.radius > 0);
    const bool blends = rounds && opts_.quality == Quality::Final;
    // The rounded mesh only where something other than a join takes it (an
    // export, a transform, a smoothing) or the blend below moves it; the seam's
    // points only for the blend or the crease.
    JoinWants wants;
    wants.rounded = blends || rounded_[static_cast<size_t>(index)];
    wants.seamPoints = blends || s.crease > 0;
    bool threw = true;
    bool ok = stage(s, cut ? "difference" : "union", t_.unite, [&] {
      bool joined = joinSolids(cut, meshes, acc.mesh, ownSeam, jr, checked, exact, wants);
      threw = false;
      return joined;
    });
    if (!ok && (threw || jr.error.empty())) return false;  // reported by stage()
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
    if (!jr.hollows.empty()) {
      double v = 0;
      for (double h : jr.hollows) v += h;
      const bool one = jr.hollows.size() == 1;
      char buf[160];
      std::snprintf(buf, sizeof buf, "the parts joined here enclose %s of %.2f mm^3 between them; %s filled, so the join is solid",
                    one ? "a hollow" : "hollows", v, one ? "it is" : "they are");
      Diagnostic d{Diagnostic::Severity::Note, s.range, buf, {}, s.trace};
      diags_.add(d);
    }
    acc.joined = true;
    acc.exact = std::move(jr.exact);
    // Creases: the inputs' (by position: those the join left whole still
    // match an edge) and, when asked for, this join's own seam.
    std::vector<Crease> creases;
    for (const Built& b : inputs) creases.insert(creases.end(), b.mesh.creases.begin(), b.mesh.creases.end());
    if (s.crease > 0)
      for (const SeamSegment& seg : ownSeam) creases.push_back({seg[0], seg[1], static_cast<float>(s.crease)});
    if (blends) {
      BlendOptions bo;
      bo.radius = s.radius;
      std::string err;
      BlendStatus st = BlendStatus::Ok;
      acc.exact.reset();  // the blend moves the surface
      if (!stage(s, "blend", t_.blend, [&] {
            st = blendSeam(acc.mesh, ownSeam, bo, err);
            return true;
          }))
        return false;
      if (st != BlendStatus::Ok) {
        std::string hint = st == BlendStatus::TooWide ? "use a smaller radius" : "";
        error(s, std::string("cannot ") + (s.kind == Solid::Kind::Blend ? "blend" : "round the cut") + " with radius " +
                     fmtMm(s.radius) + ": " + err,
              hint);
        return false;
      }
    }
    acc.mesh.creases = std::move(creases);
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
  int threads_ = 1;
  std::vector<int> uses_;  // how many joins, transforms and exports use each solid
  std::vector<char> rounded_;  // whether anything but a join uses each solid's mesh
  std::map<int, Built> memo_;
  std::map<int, Built> swept_;  // every used sweep, made up front (by the root builder)
  const Builder* parent_ = nullptr;
};

}  // namespace

std::vector<ExportNode> buildScene(const Scene& scene, const BuildOptions& opts, Diagnostics& diags,
                                   BuildTimings* timings) {
  std::vector<int> roots;
  for (const Export& e : scene.exports) roots.push_back(e.solid);
  if (roots.empty()) roots = scene.parts;
  BuildTimings local;
  Builder b(scene, opts, diags, timings ? *timings : local, roots);
  if (!b.sweepAllUsed(roots)) return {};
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
