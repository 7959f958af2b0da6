#include "pinna/sample.hpp"

#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <new>
#include <stdexcept>

#include "pinna/export.hpp"
#include "pinna/fault.hpp"
#include "pinna/fit.hpp"
#include "pinna/parallel.hpp"

namespace pinna {

namespace {

std::string earName(int index) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "ear-%04d", index);
  return buf;
}

double rounded(double v) { return std::round(v * 1000.0) / 1000.0; }

// Builds one ear and writes its files; everything it reports goes to `ear`.
void buildEar(const SampleOptions& opts, const std::vector<bool>& declared, SampledEar& ear) {
  auto t0 = std::chrono::steady_clock::now();
  Diagnostics diags;
  try {
    // Fit the script's measure params so the surface measures as drawn.
    EvalOptions eo;
    eo.defines = opts.defines;
    std::map<int, double> targets;
    for (int i = 0; i < kMeasureCount; ++i)
      if (declared[static_cast<size_t>(i)]) {
        targets[i] = ear.requested[static_cast<size_t>(i)];
        ear.applied.push_back(kMeasureNames[static_cast<size_t>(i)]);
      }
    if (faultRequested("sample", ear.name)) throw std::runtime_error("a fault injected by PINNA_FAULT");
    if (!targets.empty() && !opts.fit) {
      for (const auto& [i, v] : targets) eo.defines.push_back({kMeasureNames[static_cast<size_t>(i)], measureValueText(i, v)});
    } else if (!targets.empty()) {
      FitOptions fo;
      fo.threads = 1;
      fo.quality = opts.build.quality;
      if (fitToMeasures(opts.script, eo, targets, fo, ear.fit, diags))
        eo.defines.insert(eo.defines.end(), ear.fit.defines.begin(), ear.fit.defines.end());
    }
    // The fit ends on a build of the params it hands out; a strict build
    // (which the fit's are not) is built again.
    const bool reuse = !ear.fit.nodes.empty() && !opts.build.strict;
    Scene scene;
    Diagnostics again;  // the fit's build said it all once already
    if (!diags.hasErrors()) scene = evaluateFile(opts.script, eo, reuse ? again : diags);
    if (again.hasErrors()) diags.append(again);
    ExportModel model;
    if (!diags.hasErrors() && reuse) {
      diags.append(ear.fit.diags);
      model.nodes = std::move(ear.fit.nodes);
    } else if (!diags.hasErrors()) {
      BuildOptions bo = opts.build;
      bo.threads = 1;  // the ears are the parallel work
      model.nodes = buildScene(scene, bo, diags);
    }
    if (!diags.hasErrors() && model.nodes.empty()) diags.error({}, "the script makes no part to write");
    if (!diags.hasErrors()) {
      model.landmarks = placedLandmarks(scene);
      Mesh all;
      for (const ExportNode& n : model.nodes) all.append(n.mesh);
      std::string why;
      if (!measurePinna(all, model.landmarks, ear.measured, why)) ear.measured = Measurement{};
      std::string bytes = encodeModel(model, Format::Glb), err;
      std::filesystem::path dir(opts.outDir);
      if (!writeFileAtomic((dir / (ear.name + ".glb")).string(), bytes, err) ||
          !writeFileAtomic((dir / (ear.name + ".json")).string(), sampledEarJson(opts, ear), err))
        diags.error({}, "cannot write " + ear.name + ": " + err);
      for (const ExportNode& n : model.nodes)
        for (int32_t s : n.mesh.faceSizes) ear.triangles += static_cast<size_t>(s - 2);
    }
  } catch (const std::bad_alloc&) {
    diags.internalError({}, "out of memory while building " + ear.name);
  } catch (const std::exception& e) {
    diags.internalError({}, "internal error while building " + ear.name + ": " + e.what());
  }
  ear.ok = !diags.hasErrors();
  ear.internal = diags.hasInternalErrors();
  ear.diagnostics = diags.format();
  ear.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

std::string sampledEarJson(const SampleOptions& opts, const SampledEar& ear) {
  nlohmann::ordered_json j;
  j["ear"] = ear.name;
  j["seed"] = opts.seed;
  j["index"] = ear.index;
  j["script"] = std::filesystem::path(opts.script).filename().string();
  nlohmann::ordered_json req;
  for (int i = 0; i < kMeasureCount; ++i)
    req[kMeasureNames[static_cast<size_t>(i)]] = rounded(ear.requested[static_cast<size_t>(i)]);
  j["requested"] = req;
  nlohmann::ordered_json measured;
  for (int i = 0; i < kMeasureCount; ++i) {
    const auto& v = ear.measured.value[static_cast<size_t>(i)];
    measured[kMeasureNames[static_cast<size_t>(i)]] = v ? nlohmann::ordered_json(rounded(*v)) : nlohmann::ordered_json();
  }
  j["measured"] = measured;
  nlohmann::ordered_json params;
  for (const Define& d : ear.fit.defines) params[d.name] = d.value;
  j["params"] = params;
  j["fit"] = {{"builds", ear.fit.builds},
              {"final_builds", ear.fit.finalBuilds},
              {"converged", ear.fit.converged},
              {"homeward", ear.fit.homeward}};
  j["units"] = {{"d1-d8", "mm"}, {"theta1-theta2", "deg"}};
  j["applied"] = ear.applied;
  return j.dump(2) + "\n";
}

bool sampleEars(const SampleOptions& opts, std::vector<SampledEar>& ears, std::string& error,
                const std::function<void(const SampledEar&, int done)>& progress) {
  // Which measures does the script take as params?
  Diagnostics probe;
  EvalOptions eo;
  eo.defines = opts.defines;
  Scene scene = evaluateFile(opts.script, eo, probe);
  if (probe.hasErrors()) {
    error = probe.format();
    return false;
  }
  std::vector<bool> declared(kMeasureCount, false);
  for (const ParamInfo& p : scene.params)
    for (int i = 0; i < kMeasureCount; ++i) declared[static_cast<size_t>(i)] = declared[static_cast<size_t>(i)] || p.name == kMeasureNames[static_cast<size_t>(i)];
  std::error_code ec;
  std::filesystem::create_directories(opts.outDir, ec);
  if (!std::filesystem::is_directory(opts.outDir, ec)) {
    error = "cannot make the folder '" + opts.outDir + "'";
    return false;
  }
  ears.assign(static_cast<size_t>(std::max(0, opts.count)), SampledEar{});
  for (size_t i = 0; i < ears.size(); ++i) {
    ears[i].index = static_cast<int>(i) + 1;
    ears[i].name = earName(ears[i].index);
    ears[i].requested = drawEar(cipicPopulation(), opts.seed, i);
  }
  std::mutex m;
  int done = 0;
  parallelFor(ears.size(), resolveThreads(opts.build.threads), [&](size_t i) {
    buildEar(opts, declared, ears[i]);
    std::lock_guard<std::mutex> lock(m);
    ++done;
    if (progress) progress(ears[i], done);
  });
  return true;
}

}  // namespace pinna
