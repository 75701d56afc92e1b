// Benchmark of the segmentation pipeline (not a test): times each stage of segment_mesh on
// meshes of growing size and measures peak memory. Every case runs in a fork()ed child, so
// peaks do not accumulate; the parent reads the child's ru_maxrss through wait4.
//
//   paragraph_bench [--max-faces N] [--field height|distance|geodesic|integral-geodesic|
//                    curvature-extrema] [--levels N] [--no-synthetic] [MESH ...]
//
// Target: field + reeb + primitives under 1 s at 1M faces, peak memory under 1 GB.
#include <sys/resource.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <iostream>
#include <string>
#include <vector>

#include "paragraph/errors.h"
#include "paragraph/mesh/io.h"
#include "paragraph/mesh/shapes.h"
#include "paragraph/segment/segmentation.h"

namespace {

using namespace paragraph;

struct Case {
  std::string name;
  long estimated_faces;             // for --max-faces before generating
  std::function<TriMesh()> make;    // generate or load
};

// Fixed-size result sent from the child through a pipe.
struct Result {
  int ok = 0;
  long faces = 0;
  double load_ms = 0, validate_ms = 0, field_ms = 0, reeb_ms = 0, primitives_ms = 0;
  long segment_peak_kb = -1;  // VmHWM after resetting it post-load (-1 if the kernel cannot)
  int primitives = 0, genus = 0, cycles = 0;
  char error[256] = {0};
};

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

long read_vm_hwm_kb() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::atol(line.c_str() + 6);
  return -1;
}

bool reset_peak_rss() {
  // Writing 5 to clear_refs resets VmHWM to the current RSS (Linux >= 4.0).
  std::ofstream out("/proc/self/clear_refs");
  if (!out) return false;
  out << "5";
  out.flush();
  return static_cast<bool>(out);
}

Result run_case(const Case& c, const SegmentOptions& options) {
  Result r;
  try {
    auto t0 = std::chrono::steady_clock::now();
    const TriMesh mesh = c.make();
    r.load_ms = ms_since(t0);
    r.faces = mesh.num_faces();
    const bool reset = reset_peak_rss();
    const Segmentation seg = segment_mesh(mesh, options);
    r.segment_peak_kb = reset ? read_vm_hwm_kb() : -1;
    r.validate_ms = seg.timings.validate_ms;
    r.field_ms = seg.timings.field_ms;
    r.reeb_ms = seg.timings.reeb_ms;
    r.primitives_ms = seg.timings.primitives_ms;
    r.primitives = static_cast<int>(seg.primitives.size());
    for (const ComponentSummary& s : seg.components) {
      r.genus += s.genus;
      r.cycles += s.reeb.cycles;
    }
    r.ok = 1;
  } catch (const std::exception& e) {
    std::snprintf(r.error, sizeof r.error, "%s", e.what());
  }
  return r;
}

// Runs a case in a child process; returns false if the child failed to report.
bool run_forked(const Case& c, const SegmentOptions& options, Result& result, long& maxrss_kb) {
  int fds[2];
  if (pipe(fds) != 0) return false;
  std::cout.flush();
  const pid_t pid = fork();
  if (pid < 0) {
    close(fds[0]);
    close(fds[1]);
    return false;
  }
  if (pid == 0) {
    close(fds[0]);
    const Result r = run_case(c, options);
    const char* p = reinterpret_cast<const char*>(&r);
    size_t left = sizeof r;
    while (left > 0) {
      const ssize_t n = write(fds[1], p, left);
      if (n <= 0) break;
      p += n;
      left -= static_cast<size_t>(n);
    }
    close(fds[1]);
    _exit(r.ok ? 0 : 1);
  }
  close(fds[1]);
  char* p = reinterpret_cast<char*>(&result);
  size_t got = 0;
  while (got < sizeof result) {
    const ssize_t n = read(fds[0], p + got, sizeof result - got);
    if (n <= 0) break;
    got += static_cast<size_t>(n);
  }
  close(fds[0]);
  int status = 0;
  struct rusage usage {};
  wait4(pid, &status, 0, &usage);
  maxrss_kb = usage.ru_maxrss;  // kilobytes on Linux
  if (got != sizeof result) {
    std::snprintf(result.error, sizeof result.error, "child died (%s)",
                  WIFSIGNALED(status) ? strsignal(WTERMSIG(status)) : "no result");
    result.ok = 0;
  }
  return got == sizeof result;
}

void usage(std::ostream& os) {
  os << "usage: paragraph_bench [--max-faces N] [--field KIND] [--levels N] [--no-synthetic] [MESH ...]\n"
        "  Times segment_mesh stage by stage on synthetic tori of 10k..1M faces, genus-4 surfaces,\n"
        "  and the given mesh files; each case in its own process for a clean peak memory.\n";
}

}  // namespace

int main(int argc, char** argv) {
  long max_faces = 1100000;
  bool synthetic = true;
  SegmentOptions options;
  std::vector<std::string> files;
  std::string field_name = "height";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto need = [&](const char* what) -> std::string {
      if (i + 1 >= argc) {
        std::cerr << "paragraph_bench: error: " << what << " needs a value\n";
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--help" || a == "-h") {
      usage(std::cout);
      return 0;
    } else if (a == "--max-faces") {
      max_faces = std::atol(need("--max-faces").c_str());
    } else if (a == "--levels") {
      options.levels = std::atoi(need("--levels").c_str());
    } else if (a == "--no-synthetic") {
      synthetic = false;
    } else if (a == "--field") {
      const std::string f = need("--field");
      field_name = f;
      if (f == "height") options.field.kind = FieldKind::Height;
      else if (f == "distance") options.field.kind = FieldKind::Distance;
      else if (f == "geodesic") options.field.kind = FieldKind::Geodesic;
      else if (f == "integral-geodesic") options.field.kind = FieldKind::IntegralGeodesic;
      else if (f == "curvature-extrema") options.field.kind = FieldKind::CurvatureExtrema;
      else {
        std::cerr << "paragraph_bench: error: unknown field '" << f << "'\n";
        return 2;
      }
    } else if (!a.empty() && a[0] == '-') {
      std::cerr << "paragraph_bench: error: unknown option '" << a << "'\n";
      usage(std::cerr);
      return 2;
    } else {
      files.push_back(a);
    }
  }

  std::vector<Case> cases;
  if (synthetic) {
    // Standing tori (genus 1; height has min, two saddles, max): F = 2 * nu * nv.
    const int sizes[][2] = {{100, 50}, {200, 100}, {400, 200}, {800, 400}, {1000, 500}};
    for (const auto& s : sizes) {
      const int nu = s[0], nv = s[1];
      cases.push_back({"torus " + std::to_string(nu) + "x" + std::to_string(nv), 2L * nu * nv,
                       [nu, nv] { return torus(1.0, 0.4, nu, nv); }});
    }
    // Genus-4 surfaces from marching tetrahedra: measured about 13.75 * res^2 * g triangles.
    for (const int res : {32, 64, 128}) {
      const long estimate = std::lround(13.75 * res * res * 4);
      cases.push_back({"genus-4 res " + std::to_string(res), estimate,
                       [res] { return genus_surface(4, res); }});
    }
  }
  for (const std::string& f : files) {
    const std::string base = f.substr(f.find_last_of('/') == std::string::npos ? 0 : f.find_last_of('/') + 1);
    cases.push_back({base, 0, [f] { return read_mesh(f); }});
  }

  std::printf("paragraph_bench: segment_mesh, field %s, %d levels; one process per case\n",
              field_name.c_str(), options.levels);
  std::printf("target: field + reeb + primitives < 1000 ms at 1M faces, peak < 1024 MB\n\n");
  std::printf("%-20s %9s %9s %9s %9s %9s %9s %9s %8s %8s %10s %5s %6s\n", "case", "faces", "load ms",
              "valid ms", "field ms", "reeb ms", "prim ms", "f+r+p ms", "peak MB", "seg MB", "ms/100k f",
              "prims", "cyc=g");
  std::fflush(stdout);

  int failures = 0;
  bool target_seen = false, target_met = true;
  for (const Case& c : cases) {
    if (c.estimated_faces > max_faces) continue;
    Result r;
    long maxrss_kb = 0;
    run_forked(c, options, r, maxrss_kb);
    if (!r.ok) {
      ++failures;
      std::printf("%-20s failed: %s\n", c.name.c_str(), r.error);
      std::fflush(stdout);
      continue;
    }
    if (r.faces > max_faces) continue;  // real meshes: size known only after loading
    const double frp = r.field_ms + r.reeb_ms + r.primitives_ms;
    const double peak_mb = maxrss_kb / 1024.0;
    char seg_mb[32];
    if (r.segment_peak_kb >= 0) std::snprintf(seg_mb, sizeof seg_mb, "%.0f", r.segment_peak_kb / 1024.0);
    else std::snprintf(seg_mb, sizeof seg_mb, "-");
    std::printf("%-20s %9ld %9.1f %9.1f %9.1f %9.1f %9.1f %9.1f %8.0f %8s %10.1f %5d %6s\n", c.name.c_str(),
                r.faces, r.load_ms, r.validate_ms, r.field_ms, r.reeb_ms, r.primitives_ms, frp, peak_mb, seg_mb,
                r.faces ? frp * 1e5 / r.faces : 0.0, r.primitives, r.cycles == r.genus ? "yes" : "NO");
    std::fflush(stdout);
    if (r.faces >= 900000) {
      target_seen = true;
      const double seg_peak = r.segment_peak_kb >= 0 ? r.segment_peak_kb / 1024.0 : peak_mb;
      if (!(frp < 1000.0 && seg_peak < 1024.0)) target_met = false;
    }
  }
  std::printf("\n");
  if (target_seen)
    std::printf("target at ~1M faces (f+r+p < 1000 ms, segmentation peak < 1024 MB): %s\n",
                target_met ? "met" : "NOT met");
  else
    std::printf("target at ~1M faces: not measured (raise --max-faces)\n");
  std::printf("peak MB: the child's ru_maxrss (generation included); seg MB: peak after the mesh was built\n");
  return failures ? 1 : 0;
}
