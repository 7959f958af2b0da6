#include "pinna/fit.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>

namespace pinna {

namespace {

constexpr double kDeg = 180.0 / 3.14159265358979323846;

}  // namespace

std::map<int, double> measureTargets(const Scene& scene) {
  std::map<int, double> t;
  for (const ParamInfo& p : scene.params) {
    if (!p.overridden || p.components != 1) continue;
    for (int i = 0; i < kMeasureCount; ++i) {
      if (p.name != kMeasureNames[static_cast<size_t>(i)]) continue;
      bool angle = i >= 8;
      if (angle ? p.angleDim == 1 && p.lengthDim == 0 : p.lengthDim == 1 && p.angleDim == 0)
        t[i] = angle ? p.value.x * kDeg : p.value.x;
    }
  }
  return t;
}

double meritTerm(double error, double tolerance, double knee) {
  const double e = std::abs(error) / tolerance, k = knee / tolerance;
  return e <= k ? e * e : k * (2 * e - k);
}

bool fitToMeasures(const std::string& path, const EvalOptions& base, const std::map<int, double>& targets,
                   const FitOptions& opts, FitResult& out, Diagnostics& diags) {
  out = FitResult{};
  // The targets measure can take; the others are applied as given.
  std::vector<int> fit;
  std::map<int, double> param = targets;
  Quality quality = Quality::Preview;
  // The last build's output, and the one `m` below is of (kept when a step
  // is taken), so the caller gets the ear it measured.
  struct Built {
    std::vector<ExportNode> nodes;
    Diagnostics diags = Diagnostics();
    BuildTimings timings;
    Quality quality = Quality::Preview;
  } last, taken;
  auto build = [&](Measurement& m, Diagnostics& sink) {
    EvalOptions eo = base;
    for (const auto& [i, v] : param) eo.defines.push_back({kMeasureNames[static_cast<size_t>(i)], measureValueText(i, v)});
    Scene scene = evaluateFile(path, eo, sink);
    if (sink.hasErrors()) return false;
    BuildOptions bo;
    bo.quality = quality;
    bo.threads = opts.threads;
    BuildTimings t;
    std::vector<ExportNode> nodes = buildScene(scene, bo, sink, &t);
    ++(quality == Quality::Preview ? out.builds : out.finalBuilds);
    if (sink.hasErrors() || nodes.empty()) return false;
    Mesh all;
    for (const ExportNode& n : nodes) all.append(n.mesh);
    std::map<std::string, Vec3> marks = placedLandmarks(scene);
    std::string err;
    if (!measurePinna(all, marks, m, err)) {
      sink.error({}, "cannot measure the ear to fit it: " + err);
      return false;
    }
    for (int i : fit) {  // a step that loses a feature being fitted is a failed step
      if (m.value[static_cast<size_t>(i)]) continue;
      sink.error({}, std::string("cannot measure ") + kMeasureNames[static_cast<size_t>(i)] + " to fit it: " +
                         m.why[static_cast<size_t>(i)]);
      return false;
    }
    last.nodes = std::move(nodes);
    last.diags = sink;
    last.timings = t;
    last.quality = quality;
    return true;
  };
  auto take = [&] { taken = std::move(last), last = Built{}; };
  // The script's own value of each target's param: the ear it builds when
  // nothing is asked, where a walk back from params that do not build ends.
  // Evaluated only when a build fails.
  auto home = [&] {
    std::map<int, double> h;
    Diagnostics quiet;
    Scene scene = evaluateFile(path, base, quiet);
    for (const ParamInfo& p : scene.params)
      for (const auto& [i, v] : targets)
        if (p.name == kMeasureNames[static_cast<size_t>(i)]) h[i] = i >= 8 ? p.value.x * kDeg : p.value.x;
    for (const auto& [i, v] : targets) h.emplace(i, v);
    return h;
  };
  Measurement m;
  {
    // The asked values themselves may not build (a blend folds, a cut meets
    // a surface that crosses itself): then the fit starts halfway to the
    // script's own values, or at them.
    Diagnostics first;
    bool built = build(m, first);
    const std::map<int, double> own = built ? std::map<int, double>{} : home();
    for (double f : {0.5, 1.0}) {
      if (built) break;
      for (auto& [i, v] : param) v = targets.at(i) + (own.at(i) - targets.at(i)) * f;
      Diagnostics again;
      built = build(m, again);
      if (built) first = std::move(again), out.homeward = f;
    }
    diags.append(first);
    if (!built) return false;
    take();
  }
  for (const auto& [i, v] : targets) {
    if (m.value[static_cast<size_t>(i)]) fit.push_back(i);
    else out.unmeasured.push_back(kMeasureNames[static_cast<size_t>(i)]);
  }
  const auto n = static_cast<Eigen::Index>(fit.size());
  // What the steps aim at: the targets, or during the final polish the
  // targets less what the final build measures beyond the preview.
  Eigen::VectorXd goal(n);
  for (Eigen::Index k = 0; k < n; ++k) goal[k] = targets.at(fit[static_cast<size_t>(k)]);
  auto measured = [&](const Measurement& mm) {
    Eigen::VectorXd v(n);
    for (Eigen::Index k = 0; k < n; ++k) v[k] = *mm.value[static_cast<size_t>(fit[static_cast<size_t>(k)])];
    return v;
  };
  auto residual = [&](const Measurement& mm) -> Eigen::VectorXd { return measured(mm) - goal; };
  Eigen::MatrixXd jacobian = Eigen::MatrixXd::Identity(n, n);  // d measured / d param
  Eigen::VectorXd x(n), r = residual(m);
  for (Eigen::Index k = 0; k < n; ++k) x[k] = param[fit[static_cast<size_t>(k)]];
  // One Broyden step from x; false when no build (of up to four halvings) succeeds.
  // A trust region: each param stays within half to one and a half times
  // its target (lengths) or 20 degrees of it (angles), so a measure that
  // stops following its param (a feature at the end of its travel) cannot
  // send the step away. The region is kept per param: one that would leave
  // it stops at its edge, and the others are solved again for their own
  // measures with it held there, so the rest of the fit goes on.
  auto toleranceAt = [&](Eigen::Index k, bool polishing) {
    int i = fit[static_cast<size_t>(k)];
    return i >= 8 ? (polishing ? opts.finalAngleTolerance : opts.angleTolerance)
                  : (polishing ? opts.finalLengthTolerance : opts.lengthTolerance) * std::abs(targets.at(i));
  };
  // Whether every error is within its tolerance, and the sum of the squared
  // errors, each in its tolerance: at the current quality's, or the polish's.
  auto within = [&](const Eigen::VectorXd& res, bool polishing) {
    for (Eigen::Index k = 0; k < n; ++k)
      if (std::abs(res[k]) > toleranceAt(k, polishing)) return false;
    return true;
  };
  // An error counts by its square up to the knee (the table's tolerance)
  // and linearly beyond, so a measure far out that the ear cannot reach (a
  // feature at the end of its travel) does not outweigh the rest: coming
  // one tolerance closer from far out gains twice the knee, not twice its
  // error, and cannot pay for moving the others far away.
  auto meritAt = [&](const Eigen::VectorXd& res, bool polishing) {
    double sum = 0;
    for (Eigen::Index k = 0; k < n; ++k) {
      const int i = fit[static_cast<size_t>(k)];
      sum += meritTerm(res[k], toleranceAt(k, polishing),
                       i >= 8 ? opts.kneeAngle : opts.kneeLength * std::abs(targets.at(i)));
    }
    return sum;
  };
  auto close = [&](const Eigen::VectorXd& res) { return within(res, quality == Quality::Final); };
  auto bounded = [&](Eigen::VectorXd step, bool polishing, const Eigen::MatrixXd& jac) {
    if (!step.allFinite()) step = -r;
    std::vector<bool> held(static_cast<size_t>(n), false);
    for (Eigen::Index pass = 0; pass < n; ++pass) {
      bool clipped = false;
      for (Eigen::Index k = 0; k < n; ++k) {
        if (held[static_cast<size_t>(k)]) continue;
        int i = fit[static_cast<size_t>(k)];
        double t = targets.at(i);
        double lo = i >= 8 ? t - 20 : 0.5 * t, hi = i >= 8 ? t + 20 : 1.5 * t;
        double next = x[k] + step[k];
        if (next <= hi && next >= lo) continue;
        step[k] = std::clamp(next, lo, hi) - x[k];
        held[static_cast<size_t>(k)] = clipped = true;
      }
      if (!clipped) break;
      std::vector<Eigen::Index> free;
      for (Eigen::Index k = 0; k < n; ++k)
        if (!held[static_cast<size_t>(k)]) free.push_back(k);
      if (free.empty()) break;
      Eigen::VectorXd heldStep = step;
      heldStep(free).setZero();
      const Eigen::VectorXd rest = -(r + jac * heldStep);
      Eigen::VectorXd sf = Eigen::MatrixXd(jac(free, free)).fullPivLu().solve(Eigen::VectorXd(rest(free)));
      step(free) = sf.allFinite() ? sf : Eigen::VectorXd(rest(free));
    }
    // Nothing is left to gain when every measure still free is within its
    // tolerance: the rest stand at the edge of the region.
    bool gain = false;
    for (Eigen::Index k = 0; k < n; ++k)
      if (step[k] != 0 && std::abs(r[k]) > toleranceAt(k, polishing)) gain = true;
    if (!gain) step.setZero();
    return step;
  };
  // The measures not asked for stay about where the asked ear put them: a
  // step that loses one, or carries a length far from the fit's first build
  // of its quality and further than the ear it starts from, is refused like
  // a step that makes the ear worse (a feature not asked about has run into
  // another: the incisure's notch into the pit round the canal, where d7
  // falls from 5.2 to 1.7 mm within a twentieth of a millimetre of d1). The
  // angles are the pose's, taken on the whole outline, and a round outline
  // has no axis of its own: theta1 may turn by any amount there. How far is
  // far: `share` of the first build's length, and at least `least` mm.
  const Measurement firstPreview = m;
  auto straysBy = [&](const Measurement& next, const Measurement& from, const Measurement& first, double share,
                      double least) {
    for (int i = 0; i < kMeasureCount; ++i) {
      const auto u = static_cast<size_t>(i);
      if (targets.count(i) || !first.value[u]) continue;
      if (!next.value[u]) {
        if (from.value[u]) return true;
        continue;
      }
      if (i >= 8) continue;
      const double away = std::abs(*next.value[u] - *first.value[u]);
      const double limit = std::max(share * std::abs(*first.value[u]), least);
      const double before = from.value[u] ? std::abs(*from.value[u] - *first.value[u]) : HUGE_VAL;
      if (away > limit && away > before) return true;
    }
    return false;
  };
  auto strays = [&](const Measurement& next, const Measurement& from, const Measurement& first) {
    return straysBy(next, from, first, 0.15, 1.0);
  };
  out.converged = close(r);
  // Broyden's update of a Jacobian from a step dx that changed the measures
  // by df. Each measure grows with its own param, but a small step can seem
  // to change nothing (a faceted preview surface moves in small jumps): each
  // diagonal term is kept from collapsing, so the next step is never empty.
  auto learn = [&](Eigen::MatrixXd& jac, const Eigen::VectorXd& dx, const Eigen::VectorXd& df) {
    const double ss = dx.squaredNorm();
    if (ss > 0) jac += (df - jac * dx) * dx.transpose() / ss;
    for (Eigen::Index k = 0; k < n; ++k) jac(k, k) = std::max(jac(k, k), 0.2);
  };
  auto stepOnce = [&](int& budget) {
    Eigen::VectorXd step = bounded(-jacobian.fullPivLu().solve(r), quality == Quality::Final, jacobian);
    if (step.norm() == 0) return false;  // at the edge of the region: nothing left to try
    // A step must not make the ear worse: a measure that jumps (its feature
    // found somewhere else, or gone) would also teach the Jacobian nonsense.
    // Such a step, like one that does not build, is halved and tried again.
    auto merit = [&](const Eigen::VectorXd& res) { return meritAt(res, quality == Quality::Final); };
    Measurement nm;
    Eigen::VectorXd nr;
    bool built = false;
    for (int tries = 0; tries < 4 && !built && budget > 0; ++tries, step *= 0.5) {
      --budget;
      Eigen::VectorXd next = x + step;
      for (Eigen::Index k = 0; k < n; ++k) param[fit[static_cast<size_t>(k)]] = next[k];
      Diagnostics attempt;
      built = build(nm, attempt);
      if (!built) continue;
      nr = residual(nm);
      if (merit(nr) <= merit(r) && !strays(nm, m, firstPreview)) break;
      built = false;
    }
    if (!built) {
      for (Eigen::Index k = 0; k < n; ++k) param[fit[static_cast<size_t>(k)]] = x[k];
      return false;
    }
    Eigen::VectorXd next = x + step;
    learn(jacobian, step, nr - r);
    x = next, r = nr, m = nm;
    take();
    out.converged = close(r);
    return true;
  };
  const Eigen::VectorXd firstX = x;  // the params of the fit's first preview
  int budget = opts.maxSteps - out.builds;
  while (!out.converged && budget > 0)
    if (!stepOnce(budget)) break;
  // Preview and final builds measure a little differently (fairing and
  // subdivision round the features off): polish at the output's quality.
  if (opts.quality == Quality::Final && n > 0) {
    Measurement previewAt = m;  // the preview at x
    quality = Quality::Final;
    Measurement fm;
    Diagnostics attempt;
    // A final build can also go over an edge its preview stops short of: a
    // measure not asked that the preview read is lost, or a length not asked
    // jumps from the preview's (asked d2 10.46 mm alone, the preview steps
    // took its param to 11.7 mm, where the preview reads d2 10.50 and the
    // final surface's crus of the helix has come down onto the tragus, as it
    // does past about 10.5 mm: d1 read 29 mm, d4 nothing). Such a build
    // is no place to polish from (each step back would stray from it), so it
    // counts as one that did not build. The final surface reads up to about
    // a millimetre off its preview anyway (the default ear's d7 1.05 mm, its
    // d4 1.07), so only a jump past 3 mm and 30% counts.
    auto overEdge = [&](const Measurement& fin, const Measurement& pre) { return straysBy(fin, pre, pre, 0.3, 3.0); };
    bool finalBuilt = build(fm, attempt) && !overEdge(fm, previewAt);
    // A blend can fold at final quality where the preview had none to fold:
    // walk the params back toward the asked values (where the fit started),
    // then on toward the script's own, until a final build succeeds, so the
    // fit never hands out params that do not build. On the way to the asked
    // values a build must not have gone over an edge that both the preview
    // at the fit's end and the fit's first preview stop short of.
    Eigen::VectorXd start(n), own(n);
    const std::map<int, double> ownValues = finalBuilt ? std::map<int, double>{} : home();
    for (Eigen::Index k = 0; k < n; ++k) {
      start[k] = targets.at(fit[static_cast<size_t>(k)]);
      own[k] = finalBuilt ? start[k] : ownValues.at(fit[static_cast<size_t>(k)]);
    }
    const Eigen::VectorXd from = x;
    const std::vector<Eigen::VectorXd> back = {start + (from - start) * 0.5, start + (from - start) * 0.25, start,
                                               start + (own - start) * 0.5, own};
    bool walked = false;
    for (size_t b = 0; b < back.size() && !finalBuilt; ++b) {
      x = back[b];
      walked = true;
      for (Eigen::Index k = 0; k < n; ++k) param[fit[static_cast<size_t>(k)]] = x[k];
      Diagnostics again;
      finalBuilt = build(fm, again) && (b >= 3 || !overEdge(fm, previewAt) || !overEdge(fm, firstPreview));
      if (finalBuilt && b >= 3) out.homeward = std::max(out.homeward, b == 3 ? 0.5 : 1.0);
    }
    if (finalBuilt) {
      take();
      Built best = std::move(taken);
      Eigen::VectorXd bestX = x;
      Measurement bestM = fm;
      const Measurement firstFinal = fm;
      auto finalMerit = [&](const Measurement& mm) { return meritAt(measured(mm) - start, true); };
      auto finalClose = [&](const Measurement& mm) { return within(measured(mm) - start, true); };
      out.converged = finalClose(fm);
      // The preview the polish starts from must be of the params the final
      // build was of: after a walk back it is built again.
      quality = Quality::Preview;
      bool havePreview = !walked;
      if (!out.converged && walked) {
        Diagnostics quiet;
        havePreview = build(previewAt, quiet);
      }
      // The polish. A final build measures about what the preview of the
      // same params measures, plus an offset that changes slowly with them
      // (fairing and subdivision round the features off). Each round has
      // three places to try: where the cheap preview steps lead when aimed
      // at the targets less that offset, one step of the final builds'
      // Jacobian (below) from the final build's own errors, and the step of
      // one param alone (further below). A final build at each, then halfway
      // to it, in turn, until one is closer to the targets than the best
      // final build so far; that one is kept.
      // The final builds' own Jacobian: the preview's to begin with, then
      // corrected by each final build of the polish (a Broyden update from
      // the best one). The final surface can respond to a param more
      // steeply than the preview, and in steps (the notch's width moved
      // 0.33 mm at its final build for 0.12 mm of its param, where the
      // preview's slope sent the steps past it and back, round after round).
      Eigen::MatrixXd finalJacobian = jacobian;
      int finals = opts.finalSteps;
      while (havePreview && !out.converged && finals > 0) {
        goal = start - (measured(bestM) - measured(previewAt));
        x = bestX, m = previewAt, r = residual(previewAt);
        int previews = opts.polishSteps;
        while (!close(r) && previews > 0)
          if (!stepOnce(previews)) break;
        std::vector<Eigen::VectorXd> steps;
        std::vector<std::optional<Measurement>> previewOf;  // of the full step, when built
        if (x != bestX) steps.push_back(x - bestX), previewOf.push_back(m);
        r = measured(bestM) - start;
        x = bestX;
        // Bounded by the polish's tolerances: the final build's errors.
        const Eigen::VectorXd linear = bounded(-finalJacobian.fullPivLu().solve(r), true, finalJacobian);
        if (linear.norm() > 0) steps.push_back(linear), previewOf.push_back(std::nullopt);
        // And the param of the measure furthest out alone, by its own
        // slope: near the end one measure is often all that is left out, and
        // the joint steps, which move every param, can keep making the others
        // worse by more than they gain on it. When it is the only one out,
        // it is tried first. Bounded like any step: a param at the edge of
        // its range is held there and the others are solved again.
        Eigen::Index worst = 0;
        int outside = 0;
        for (Eigen::Index k = 0; k < n; ++k) {
          if (std::abs(r[k]) > toleranceAt(k, true)) ++outside;
          if (std::abs(r[k]) / toleranceAt(k, true) > std::abs(r[worst]) / toleranceAt(worst, true)) worst = k;
        }
        if (outside > 0) {
          Eigen::VectorXd alone = Eigen::VectorXd::Zero(n);
          alone[worst] = -r[worst] / finalJacobian(worst, worst);
          alone = bounded(alone, true, finalJacobian);
          if (alone.norm() > 0) {
            const std::ptrdiff_t at = outside == 1 ? 0 : static_cast<std::ptrdiff_t>(steps.size());
            steps.insert(steps.begin() + at, alone);
            previewOf.insert(previewOf.begin() + at, std::nullopt);
          }
        }
        // Last, when the best final build so far measures that measure
        // further from its target than the fit's first preview did, the
        // same param alone back to where the fit began: a measure can read
        // one way in the preview and another once the surface is smoothed,
        // and the preview steps, each gaining a little along a plateau, can
        // take its param far past where the final builds read best (asked
        // d3 20 mm with d6 30 and d1 22, the preview's d3 stood near 17.1 mm
        // from a param of 19 to 25 mm, the steps went to 24.6, and the final
        // build there measured 13.08 where 19 to 23 measure 17.0 to 17.3).
        // Where the fit has only come closer, going back cannot help, and
        // the final builds it would cost are not spent.
        if (outside > 0 && firstX[worst] != bestX[worst] &&
            std::abs(r[worst]) > std::abs(measured(firstPreview)[worst] - start[worst])) {
          Eigen::VectorXd toFirst = Eigen::VectorXd::Zero(n);
          toFirst[worst] = firstX[worst] - bestX[worst];
          steps.push_back(toFirst);
          previewOf.push_back(std::nullopt);
        }
        bool better = false;
        for (size_t c = 0; c < steps.size() && !better; ++c)
          for (int half = 0; half < 2 && finals > 0 && !better; ++half) {
            --finals;
            x = bestX + steps[c] * (half ? 0.5 : 1.0);
            for (Eigen::Index k = 0; k < n; ++k) param[fit[static_cast<size_t>(k)]] = x[k];
            quality = Quality::Final;
            Diagnostics again;
            Measurement cm;
            const bool built = build(cm, again);
            quality = Quality::Preview;
            if (built) learn(finalJacobian, x - bestX, measured(cm) - measured(bestM));
            if (!built || finalMerit(cm) >= finalMerit(bestM) || strays(cm, bestM, firstFinal)) continue;
            better = true;
            take();
            best = std::move(taken);
            bestM = cm;
            // The next round's offset needs the preview of these params.
            Measurement stepped = previewOf[c].value_or(Measurement{});
            Diagnostics quiet;
            if ((half || !previewOf[c]) && !build(stepped, quiet)) finals = 0;
            bestX = x, previewAt = stepped;
          }
        if (!better) break;
        out.converged = finalClose(bestM);
      }
      quality = Quality::Final;
      out.converged = finalClose(bestM);
      x = bestX, m = bestM, taken = std::move(best);
      for (Eigen::Index k = 0; k < n; ++k) param[fit[static_cast<size_t>(k)]] = x[k];
    }
  }
  out.measured = m;
  for (const auto& [i, v] : param) out.defines.push_back({kMeasureNames[static_cast<size_t>(i)], measureValueText(i, v)});
  if (taken.quality == opts.quality) {
    out.nodes = std::move(taken.nodes);
    out.diags = std::move(taken.diags);
    out.timings = taken.timings;
  }
  return true;
}

}  // namespace pinna
