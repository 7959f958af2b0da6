// Benchmarks of each pipeline stage on models/ear.ear, whole builds at both
// qualities (in this process, and as whole `pinna build` processes with
// their peak memory), the peer workload, and scaling runs whose fitted
// exponents are printed at the end (run with bench/run; not part of the
// tests).
#include <benchmark/benchmark.h>
#include <fcntl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "pinna/build.hpp"
#include "pinna/eval.hpp"
#include "pinna/export.hpp"
#include "pinna/grammar.hpp"
#include "pinna/kernel.hpp"
#include "pinna/mesh.hpp"
#include "pinna/smooth.hpp"
#include "pinna/sweep.hpp"

namespace pinna {
namespace {

std::string readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

const std::string kEar = std::string(PINNA_SOURCE_DIR) + "/models/ear.ear";

Scene evaluate(const std::string& path) {
  Diagnostics d;
  Scene s = evaluateFile(path, EvalOptions{}, d);
  if (d.hasErrors()) std::fprintf(stderr, "%s", d.format().c_str());
  return s;
}

// The ear's intermediate values, made once.
struct Ear {
  std::string text = readFile(kEar);
  Scene scene = evaluate(kEar);
  std::vector<PartMesh> parts;
  std::vector<Mesh> posed;               // the parts of `pinna = blend(...)`, posed
  std::vector<const Mesh*> pinnaInputs;  // as the build passes them to its join
  Mesh united;                           // their union
  std::vector<SeamSegment> seam;
  Mesh preview, final;                   // the whole build at each quality
  int smoothLevel = 1;                   // the level the script smooths to
  Ear() {
    Diagnostics d;
    parts = sweepAll(scene, SweepOptions{}, d);
    // Each input is a sweep, or transforms of one (pinna_frame(...)).
    for (const Solid& s : scene.solids)
      if (s.name == "pinna")
        for (int in : s.inputs) {
          Mat4 pose(1.0);
          while (scene.solids[static_cast<size_t>(in)].kind == Solid::Kind::Transform) {
            pose = pose * scene.solids[static_cast<size_t>(in)].matrix;
            in = scene.solids[static_cast<size_t>(in)].inputs[0];
          }
          for (const PartMesh& p : parts)
            if (p.solid == in) posed.push_back(transformed(p.mesh, pose));
        }
    for (const Mesh& m : posed) pinnaInputs.push_back(&m);
    for (const Solid& s : scene.solids)
      if (s.kind == Solid::Kind::Smooth) smoothLevel = s.level;
    JoinResult jr;
    joinSolids(false, pinnaInputs, united, seam, jr, std::vector<bool>(pinnaInputs.size(), true));
    BuildOptions bo;
    bo.quality = Quality::Preview;
    preview = buildScene(scene, bo, d)[0].mesh;
    bo.quality = Quality::Final;
    final = buildScene(scene, bo, d)[0].mesh;
  }
};

const Ear& ear() {
  static Ear e;
  return e;
}

void BM_Parse(benchmark::State& st) {
  auto file = std::make_shared<SourceFile>(kEar, ear().text);
  for (auto _ : st) {
    Diagnostics d;
    benchmark::DoNotOptimize(parse(file, d));
  }
}
BENCHMARK(BM_Parse)->Unit(benchmark::kMicrosecond);

void BM_Evaluate(benchmark::State& st) {
  for (auto _ : st) benchmark::DoNotOptimize(evaluate(kEar));
}
BENCHMARK(BM_Evaluate)->Unit(benchmark::kMillisecond);

void BM_Sweep(benchmark::State& st) {
  for (auto _ : st) {
    Diagnostics d;
    benchmark::DoNotOptimize(sweepAll(ear().scene, SweepOptions{}, d));
  }
}
BENCHMARK(BM_Sweep)->Unit(benchmark::kMillisecond);

void BM_Union(benchmark::State& st) {
  if (ear().pinnaInputs.size() < 2) return st.SkipWithError("models/ear.ear has no 'pinna' join of swept parts");
  for (auto _ : st) {
    Mesh out;
    std::vector<SeamSegment> seam;
    JoinResult jr;
    // Checked sweeps, as a build passes them (the check is its own stage).
    joinSolids(false, ear().pinnaInputs, out, seam, jr, std::vector<bool>(ear().pinnaInputs.size(), true));
    benchmark::DoNotOptimize(out);
  }
  st.counters["inputs"] = static_cast<double>(ear().pinnaInputs.size());
}
BENCHMARK(BM_Union)->Unit(benchmark::kMillisecond);

void BM_Blend(benchmark::State& st) {
  if (ear().seam.empty()) return st.SkipWithError("the union of the ear's 'pinna' parts has no seam");
  BlendOptions bo;
  bo.radius = 2.5;
  for (auto _ : st) {
    st.PauseTiming();
    Mesh m = ear().united;
    st.ResumeTiming();
    std::string err;
    blendSeam(m, ear().seam, bo, err);
    benchmark::DoNotOptimize(m);
  }
}
BENCHMARK(BM_Blend)->Unit(benchmark::kMillisecond);

void BM_Smooth(benchmark::State& st) {
  SmoothOptions so;
  so.level = ear().smoothLevel;
  for (auto _ : st) {
    Mesh out;
    std::string err;
    smoothMesh(ear().preview, so, out, err);
    benchmark::DoNotOptimize(out);
  }
  st.counters["faces_in"] = static_cast<double>(ear().preview.faceSizes.size());
  st.counters["level"] = so.level;
}
BENCHMARK(BM_Smooth)->Unit(benchmark::kMillisecond);

void BM_Export(benchmark::State& st) {
  ExportModel m;
  m.nodes.push_back({"ear", ear().final});
  for (auto _ : st) benchmark::DoNotOptimize(encodeModel(m, Format::Glb));
  st.counters["triangles"] = static_cast<double>(ear().final.faceSizes.size());
}
BENCHMARK(BM_Export)->Unit(benchmark::kMillisecond);

void buildWhole(benchmark::State& st, const std::string& path, Quality q) {
  for (auto _ : st) {
    Scene s = evaluate(path);
    Diagnostics d;
    BuildOptions bo;
    bo.quality = q;
    auto nodes = buildScene(s, bo, d);
    benchmark::DoNotOptimize(nodes);
  }
}
void BM_BuildEarPreview(benchmark::State& st) { buildWhole(st, kEar, Quality::Preview); }
void BM_BuildEarFinal(benchmark::State& st) { buildWhole(st, kEar, Quality::Final); }
void BM_BuildTubesSmall(benchmark::State& st) {
  buildWhole(st, std::string(PINNA_SOURCE_DIR) + "/bench/workloads/tubes-small.ear", Quality::Final);
}
BENCHMARK(BM_BuildEarPreview)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_BuildEarFinal)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_BuildTubesSmall)->Unit(benchmark::kMillisecond)->Iterations(3);

// Whole `pinna build` processes, as the targets are stated: the
// wall time of each run (start-up and writing the file included) and, as a
// counter, the run's peak resident memory, read from wait4. The pinna
// executable is the one beside this program (bench/run builds both).
void processBuild(benchmark::State& st, std::vector<std::string> args) {
  namespace fs = std::filesystem;
  const std::string exe = (fs::read_symlink("/proc/self/exe").parent_path() / "pinna").string();
  const std::string out = (fs::temp_directory_path() / ("pinna-bench-" + std::to_string(getpid()) + ".glb")).string();
  args.insert(args.begin(), {exe, "build"});
  args.insert(args.end(), {"-o", out});
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  long peakKb = 0;
  for (auto _ : st) {
    pid_t pid = fork();
    if (pid == 0) {
      int null = open("/dev/null", O_WRONLY);
      dup2(null, 1);
      dup2(null, 2);
      execv(argv[0], argv.data());
      _exit(127);
    }
    int status = 0;
    rusage ru{};
    if (pid < 0 || wait4(pid, &status, 0, &ru) != pid || !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
      st.SkipWithError(("could not run " + exe).c_str());
      break;
    }
    peakKb = std::max(peakKb, ru.ru_maxrss);
  }
  std::error_code ec;
  fs::remove(out, ec);
  st.counters["peak_MB"] = static_cast<double>(peakKb) / 1024.0;
}
void BM_ProcessEarPreview(benchmark::State& st) { processBuild(st, {kEar, "--quality", "preview"}); }
void BM_ProcessEarFinal(benchmark::State& st) { processBuild(st, {kEar}); }
// Medians of five, as the README's table gives them.
void medianOfFive(benchmark::internal::Benchmark* b) {
  b->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1)->Repetitions(5)->ReportAggregatesOnly(true);
}
BENCHMARK(BM_ProcessEarPreview)->Apply(medianOfFive);
BENCHMARK(BM_ProcessEarFinal)->Apply(medianOfFive);

// Scaling: every sweep of the ear with samples and sections (between) times k.
Scene scaled(int k) {
  Scene s = ear().scene;
  for (Solid& solid : s.solids) {
    if (solid.kind != Solid::Kind::Sweep) continue;
    solid.settings.samples *= k;
    solid.settings.between = (solid.settings.between + 1) * k - 1;
  }
  return s;
}

size_t points(const Scene& s) {
  size_t n = 0;
  for (const Solid& solid : s.solids)
    if (solid.kind == Solid::Kind::Sweep) n += sweepPointCount(solid);
  return n;
}

void BM_SweepScaling(benchmark::State& st) {
  Scene s = scaled(static_cast<int>(st.range(0)));
  for (auto _ : st) {
    Diagnostics d;
    benchmark::DoNotOptimize(sweepAll(s, SweepOptions{}, d));
  }
  st.counters["points"] = static_cast<double>(points(s));
}
BENCHMARK(BM_SweepScaling)->Arg(1)->Arg(2)->Arg(4)->Arg(8)->Unit(benchmark::kMillisecond);

void BM_PreviewBuildScaling(benchmark::State& st) {
  Scene s = scaled(static_cast<int>(st.range(0)));
  for (auto _ : st) {
    Diagnostics d;
    BuildOptions bo;
    bo.quality = Quality::Preview;
    benchmark::DoNotOptimize(buildScene(s, bo, d));
  }
  st.counters["points"] = static_cast<double>(points(s));
}
BENCHMARK(BM_PreviewBuildScaling)->Arg(1)->Arg(2)->Arg(4)->Unit(benchmark::kMillisecond)->Iterations(2);

// Prints, after the usual table, the exponent b of time ~ points^b fitted by
// least squares on log-log for each scaling family.
class FitReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const Run& r : runs) {
      auto it = r.counters.find("points");
      std::string name = r.benchmark_name();
      if (it == r.counters.end() || name.find("Scaling") == std::string::npos) continue;
      std::string family = name.substr(0, name.find('/'));
      fits_[family].push_back({std::log(static_cast<double>(it->second)), std::log(r.GetAdjustedRealTime())});
    }
  }
  void Finalize() override {
    ConsoleReporter::Finalize();
    for (const auto& [family, pts] : fits_) {
      double n = static_cast<double>(pts.size()), sx = 0, sy = 0, sxx = 0, sxy = 0;
      for (const auto& [x, y] : pts) sx += x, sy += y, sxx += x * x, sxy += x * y;
      double b = (n * sxy - sx * sy) / (n * sxx - sx * sx);
      std::printf("%s: time ~ (samples x sections)^%.2f over %zu sizes\n", family.c_str(), b, pts.size());
    }
  }

 private:
  std::map<std::string, std::vector<std::pair<double, double>>> fits_;
};

}  // namespace
}  // namespace pinna

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  pinna::FitReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  return 0;
}
