#include "pinna/fit.hpp"

#include <Eigen/Dense>

#include <cmath>
#include <cstdio>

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

bool fitToMeasures(const std::string& path, const EvalOptions& base, const std::map<int, double>& targets,
                   const FitOptions& opts, FitResult& out, Diagnostics& diags) {
  out = FitResult{};
  // The targets measure can take; the others are applied as given.
  std::vector<int> fit;
  std::map<int, double> param = targets;
  auto build = [&](Measurement& m, Diagnostics& sink) {
    EvalOptions eo = base;
    for (const auto& [i, v] : param) eo.defines.push_back({kMeasureNames[static_cast<size_t>(i)], measureValueText(i, v)});
    Scene scene = evaluateFile(path, eo, sink);
    if (sink.hasErrors()) return false;
    BuildOptions bo;
    bo.quality = Quality::Preview;
    bo.threads = opts.threads;
    std::vector<ExportNode> nodes = buildScene(scene, bo, sink);
    ++out.builds;
    if (sink.hasErrors() || nodes.empty()) return false;
    Mesh all;
    for (const ExportNode& n : nodes) all.append(n.mesh);
    std::map<std::string, Vec3> marks;
    for (const Landmark& l : scene.landmarks)
      if (l.kind == Landmark::Kind::Point) marks[l.name] = l.point;
    std::string err;
    if (!measurePinna(all, marks, m, err)) {
      sink.error({}, "cannot measure the ear to fit it: " + err);
      return false;
    }
    return true;
  };
  Measurement m;
  if (!build(m, diags)) return false;
  for (const auto& [i, v] : targets) {
    if (m.value[static_cast<size_t>(i)]) fit.push_back(i);
    else out.unmeasured.push_back(kMeasureNames[static_cast<size_t>(i)]);
  }
  const auto n = static_cast<Eigen::Index>(fit.size());
  auto residual = [&](const Measurement& mm) {
    Eigen::VectorXd r(n);
    for (Eigen::Index k = 0; k < n; ++k) {
      int i = fit[static_cast<size_t>(k)];
      r[k] = *mm.value[static_cast<size_t>(i)] - targets.at(i);
    }
    return r;
  };
  auto close = [&](const Eigen::VectorXd& r) {
    for (Eigen::Index k = 0; k < n; ++k) {
      int i = fit[static_cast<size_t>(k)];
      double tol = i >= 8 ? opts.angleTolerance : opts.lengthTolerance * std::abs(targets.at(i));
      if (std::abs(r[k]) > tol) return false;
    }
    return true;
  };
  Eigen::MatrixXd jacobian = Eigen::MatrixXd::Identity(n, n);  // d measured / d param
  Eigen::VectorXd x(n), r = residual(m);
  for (Eigen::Index k = 0; k < n; ++k) x[k] = param[fit[static_cast<size_t>(k)]];
  out.converged = close(r);
  while (!out.converged && out.builds < opts.maxSteps) {
    Eigen::VectorXd step = -jacobian.fullPivLu().solve(r);
    if (!step.allFinite()) step = -r;
    // A step whose build fails (the params went past what the script can
    // make) is halved, up to three times; then the fit stops where it is.
    Measurement nm;
    bool built = false;
    for (int tries = 0; tries < 4 && !built && out.builds < opts.maxSteps; ++tries, step *= 0.5) {
      Eigen::VectorXd next = x + step;
      for (Eigen::Index k = 0; k < n; ++k) param[fit[static_cast<size_t>(k)]] = next[k];
      Diagnostics attempt;
      built = build(nm, attempt);
      if (built) break;
    }
    if (!built) {
      for (Eigen::Index k = 0; k < n; ++k) param[fit[static_cast<size_t>(k)]] = x[k];
      break;
    }
    Eigen::VectorXd next = x + step;
    Eigen::VectorXd nr = residual(nm);
    // Broyden's update: the Jacobian now maps this step to the change it made.
    double ss = step.squaredNorm();
    if (ss > 0) jacobian += ((nr - r) - jacobian * step) * step.transpose() / ss;
    x = next, r = nr, m = nm;
    out.converged = close(r);
  }
  out.measured = m;
  for (const auto& [i, v] : param) out.defines.push_back({kMeasureNames[static_cast<size_t>(i)], measureValueText(i, v)});
  return true;
}

}  // namespace pinna
