// The `paragraph` command. Each subcommand is one entry of kCommands (name, summary, usage,
// run); a later stage (unwrap, skeleton, remesh) adds a function pair and a table row.
//
// Exit status: 0 success, 1 bad input or failed computation (paragraph::Error), 2 usage error.
#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "paragraph/errors.h"
#include "paragraph/mesh/io.h"
#include "paragraph/mesh/mesh.h"
#include "paragraph/param/charts.h"
#include "paragraph/reeb/reeb_graph.h"
#include "paragraph/report/json.h"
#include "paragraph/report/obj.h"
#include "paragraph/report/render.h"
#include "paragraph/report/svg.h"
#include "paragraph/segment/segmentation.h"

namespace fs = std::filesystem;

namespace {

constexpr const char* kVersion = "0.1.0";

// Bad command line: reported with a hint to --help, exit status 2.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// --- Argument parsing --------------------------------------------------------------------------

// Options of a subcommand: flags (no value) and valued options, "--name value" or "--name=value";
// everything else is positional. "--" ends the options.
struct ParsedArgs {
  std::map<std::string, std::string> values;
  std::vector<std::string> flags;
  std::vector<std::string> positional;
  bool has(const std::string& name) const {
    return values.count(name) || std::find(flags.begin(), flags.end(), name) != flags.end();
  }
  std::optional<std::string> get(const std::string& name) const {
    auto it = values.find(name);
    if (it == values.end()) return std::nullopt;
    return it->second;
  }
};

ParsedArgs parse_args(const std::vector<std::string>& args, const std::vector<std::string>& valued,
                      const std::vector<std::string>& flags) {
  ParsedArgs out;
  bool options_done = false;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (options_done || a.size() < 2 || a[0] != '-' || a == "-") {
      out.positional.push_back(a);
      continue;
    }
    if (a == "--") {
      options_done = true;
      continue;
    }
    std::string name = a, value;
    bool inline_value = false;
    if (const auto eq = a.find('='); eq != std::string::npos && a.rfind("--", 0) == 0) {
      name = a.substr(0, eq);
      value = a.substr(eq + 1);
      inline_value = true;
    }
    if (name == "-h") name = "--help";
    if (std::find(valued.begin(), valued.end(), name) != valued.end()) {
      if (!inline_value) {
        if (i + 1 >= args.size()) throw UsageError("option " + name + " needs a value");
        value = args[++i];
      }
      if (out.values.count(name)) throw UsageError("option " + name + " given twice");
      out.values[name] = value;
    } else if (std::find(flags.begin(), flags.end(), name) != flags.end()) {
      if (inline_value) throw UsageError("option " + name + " takes no value");
      out.flags.push_back(name);
    } else {
      throw UsageError("unknown option '" + a + "'");
    }
  }
  return out;
}

int parse_int(const std::string& option, const std::string& text, int lo, int hi) {
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(text.c_str(), &end, 10);
  if (text.empty() || *end != '\0' || errno != 0 || v < lo || v > hi)
    throw UsageError(option + " expects an integer in [" + std::to_string(lo) + ", " +
                     std::to_string(hi) + "], got '" + text + "'");
  return static_cast<int>(v);
}

double parse_double(const std::string& option, const std::string& text, double lo, double hi) {
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0' || errno != 0 || !std::isfinite(v) || v < lo || v > hi) {
    char range[96];
    std::snprintf(range, sizeof range, "[%g, %g]", lo, hi);
    throw UsageError(option + " expects a number in " + range + ", got '" + text + "'");
  }
  return v;
}

// --- paragraph segment -------------------------------------------------------------------------

// The segmentation options shared by `segment` and `unwrap`.
const std::vector<std::string> kSegmentValued = {"--field", "--axis", "--levels", "--boundary", "--json", "--labels"};

const char* kSegmentOptionsHelp =
    "  --field KIND       height (default) | distance | geodesic | integral-geodesic |\n"
    "                     curvature-extrema\n"
    "  --axis A           height direction: x | y | z, or 'ax,ay,az' (default: the longest\n"
    "                     side of the bounding box); --field height only\n"
    "  --levels N         contour levels per component (default 16)\n"
    "  --boundary MODE    edges (default): primitive borders follow mesh edges;\n"
    "                     exact: contours are inserted and triangles split\n"
    "  --json FILE        write the JSON report (docs/report.md)\n"
    "  --labels FILE      write the primitive id of every face of the input file, one per\n"
    "                     line, in file order\n";


void segment_usage(std::ostream& os) {
  os << "usage: paragraph segment MESH [options]\n"
        "\n"
        "Segments MESH (OBJ, OFF, PLY, STL) into cones, cylinders and bodies along the contours\n"
        "of a mapping function, and prints the mesh, its Extended Reeb graph and the primitives.\n"
        "\n"
        "options:\n"
     << kSegmentOptionsHelp
     << "  --out DIR          create DIR with report.json, labels.txt, segmentation.ply (faces\n"
        "                     colored by primitive) and segmentation.png\n"
        "  --quiet            print nothing on success\n"
        "  -h, --help         show this help\n"
        "\n"
        "Files are written atomically, and only after the segmentation succeeded.\n"
        "\n"
        "example:\n"
        "  paragraph segment tests/data/fertility.off --field height --out out/demo\n";
}

paragraph::FieldKind parse_field(const std::string& s) {
  using paragraph::FieldKind;
  if (s == "height") return FieldKind::Height;
  if (s == "distance") return FieldKind::Distance;
  if (s == "geodesic") return FieldKind::Geodesic;
  if (s == "integral-geodesic") return FieldKind::IntegralGeodesic;
  if (s == "curvature-extrema") return FieldKind::CurvatureExtrema;
  throw UsageError("--field: unknown field '" + s +
                   "' (height, distance, geodesic, integral-geodesic, curvature-extrema)");
}

Eigen::Vector3d parse_axis(const std::string& s) {
  if (s == "x" || s == "X") return Eigen::Vector3d::UnitX();
  if (s == "y" || s == "Y") return Eigen::Vector3d::UnitY();
  if (s == "z" || s == "Z") return Eigen::Vector3d::UnitZ();
  Eigen::Vector3d v;
  std::stringstream ss(s);
  std::string part;
  int n = 0;
  while (std::getline(ss, part, ',')) {
    char* end = nullptr;
    const double d = std::strtod(part.c_str(), &end);
    if (n >= 3 || part.empty() || *end != '\0' || !std::isfinite(d))
      throw UsageError("--axis expects x, y, z or 'ax,ay,az', got '" + s + "'");
    v[n++] = d;
  }
  if (n != 3 || !(v.norm() > 0)) throw UsageError("--axis expects x, y, z or a non-zero 'ax,ay,az', got '" + s + "'");
  return v.normalized();
}

std::string fmt(const char* format, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}

template <class T>
std::string plural(T n, const std::string& one, const std::string& many = "") {
  return std::to_string(n) + " " + (n == 1 ? one : (many.empty() ? one + "s" : many));
}

void print_summary(std::ostream& os, const std::string& command, const std::string& path,
                   const paragraph::TriMesh& input, const paragraph::Segmentation& seg,
                   const std::vector<std::string>& violations, double load_ms, double segment_ms) {
  using namespace paragraph;
  int genus = 0, boundary = 0;
  for (const ComponentSummary& c : seg.components) {
    genus += c.genus;
    boundary += c.boundary_loops;
  }
  const int faces = report::polygon_count(input);
  os << "paragraph " << command << " " << path << "\n\n";
  os << "mesh        " << plural(input.num_vertices(), "vertex", "vertices") << ", "
     << plural(faces, "face");
  if (faces != input.num_faces()) os << " (" << plural(input.num_faces(), "triangle") << ")";
  os << ", " << plural(seg.components.size(), "component") << ", "
     << plural(boundary, "boundary loop") << ", genus " << genus << "\n";
  if (seg.components.size() > 1) {
    os << "            genus per component:";
    for (const ComponentSummary& c : seg.components) os << " " << c.genus;
    os << "\n";
  }
  if (seg.reoriented_faces) os << "            " << plural(seg.reoriented_faces, "face") << " reoriented\n";
  if (seg.mesh.num_faces() != input.num_faces())
    os << "            " << plural(seg.mesh.num_faces(), "triangle") << " after inserting contours\n";

  std::map<std::string, int> kinds;
  int nodes = 0, arcs = 0, cycles = 0;
  for (const ComponentSummary& c : seg.components) {
    for (const reeb::ReebNode& n : c.reeb.nodes) ++kinds[reeb::to_string(n.kind)];
    nodes += static_cast<int>(c.reeb.nodes.size());
    arcs += static_cast<int>(c.reeb.arcs.size());
    cycles += c.reeb.cycles;
  }
  os << "\nreeb graph  " << plural(nodes, "node") << " (";
  bool first = true;
  for (const auto& [k, n] : kinds) {
    os << (first ? "" : ", ") << n << " " << k;
    first = false;
  }
  os << "), " << plural(arcs, "arc") << ", " << plural(cycles, "cycle") << "\n";
  bool all_match = cycles == genus;
  for (const ComponentSummary& c : seg.components) all_match = all_match && c.reeb.cycles == c.genus;
  os << "            cycles == genus: " << (all_match ? "yes" : "NO") << " (" << cycles
     << " == " << genus << ")\n";
  if (!all_match && seg.components.size() > 1) {
    for (const ComponentSummary& c : seg.components)
      if (c.reeb.cycles != c.genus)
        os << "            component " << c.component << ": " << c.reeb.cycles << " cycles, genus "
           << c.genus << "\n";
  }

  int counts[3] = {0, 0, 0};
  for (const Primitive& p : seg.primitives)
    ++counts[p.type == PrimitiveType::Cone ? 0 : p.type == PrimitiveType::Cylinder ? 1 : 2];
  os << "\nprimitives  " << seg.primitives.size() << ": " << plural(counts[0], "cone") << ", "
     << plural(counts[1], "cylinder") << ", " << plural(counts[2], "body", "bodies") << "\n";
  int adjacencies = 0;
  for (const BoundaryLoop& l : seg.loops) adjacencies += l.primitive_b >= 0;
  os << "            " << plural(adjacencies, "shared contour") << ", "
     << plural(static_cast<int>(seg.loops.size()) - adjacencies, "mesh-boundary loop") << "\n";
  double total_area = 0;
  for (const Primitive& p : seg.primitives) total_area += p.area;
  constexpr size_t kMaxRows = 40;
  char line[160];
  std::snprintf(line, sizeof line, "   %5s  %-9s %9s %6s %6s %12s %7s\n", "id", "type", "faces", "loops",
                "genus", "area", "area%");
  os << "\n" << line;
  for (size_t i = 0; i < seg.primitives.size() && i < kMaxRows; ++i) {
    const Primitive& p = seg.primitives[i];
    std::snprintf(line, sizeof line, "   %5d  %-9s %9zu %6zu %6d %12.6g %6.1f%%\n", p.id, to_string(p.type),
                  p.faces.size(), p.loops.size(), p.genus, p.area,
                  total_area > 0 ? 100.0 * p.area / total_area : 0.0);
    os << line;
  }
  if (seg.primitives.size() > kMaxRows)
    os << "   ... " << seg.primitives.size() - kMaxRows << " more (see the JSON report)\n";

  if (!seg.notes.empty()) {
    os << "\nnotes\n";
    for (const std::string& n : seg.notes) os << "  - " << n << "\n";
  }
  if (!violations.empty()) {
    os << "\nWARNING     the segmentation misses its guarantees (also in the report's \"violations\"):\n";
    for (const std::string& v : violations) os << "  - " << v << "\n";
  }
  const StageTimings& t = seg.timings;
  os << "\ntimings     load " << fmt("%.1f", load_ms) << " ms, validate " << fmt("%.1f", t.validate_ms)
     << " ms, field " << fmt("%.1f", t.field_ms) << " ms, reeb " << fmt("%.1f", t.reeb_ms)
     << " ms, primitives " << fmt("%.1f", t.primitives_ms) << " ms; segment_mesh total "
     << fmt("%.1f", segment_ms) << " ms\n";
}

std::string labels_text(const std::vector<int>& labels) {
  std::string out;
  out.reserve(labels.size() * 4);
  for (const int l : labels) {
    out += std::to_string(l);
    out.push_back('\n');
  }
  return out;
}

std::vector<std::string> concat(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

// The one MESH positional argument of a command.
std::string mesh_argument(const ParsedArgs& a, const std::string& command) {
  if (a.positional.empty()) throw UsageError(command + ": missing MESH argument");
  if (a.positional.size() > 1)
    throw UsageError(command + ": one MESH expected, got '" + a.positional[1] + "' too");
  return a.positional[0];
}

void check_readable(const std::string& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw paragraph::IOError("cannot read '" + path + "': no such file");
  if (fs::is_directory(path, ec)) throw paragraph::IOError("cannot read '" + path + "': it is a directory");
}

paragraph::SegmentOptions parse_segment_options(const ParsedArgs& a) {
  using namespace paragraph;
  SegmentOptions options;
  if (auto v = a.get("--field")) options.field.kind = parse_field(*v);
  if (auto v = a.get("--axis")) {
    if (options.field.kind != FieldKind::Height) throw UsageError("--axis applies to --field height only");
    options.field.axis = parse_axis(*v);
  }
  if (auto v = a.get("--levels")) options.levels = parse_int("--levels", *v, 1, 100000);
  if (auto v = a.get("--boundary")) {
    if (*v == "edges") options.boundary = BoundaryMode::AlongEdges;
    else if (*v == "exact") options.boundary = BoundaryMode::Exact;
    else throw UsageError("--boundary expects edges or exact, got '" + *v + "'");
  }
  return options;
}

int run_segment(const std::vector<std::string>& args) {
  using namespace paragraph;
  const ParsedArgs a = parse_args(args, concat(kSegmentValued, {"--out"}), {"--quiet", "--help"});
  if (a.has("--help")) {
    segment_usage(std::cout);
    return 0;
  }
  const std::string path = mesh_argument(a, "segment");
  const SegmentOptions options = parse_segment_options(a);
  const bool quiet = a.has("--quiet");
  const std::optional<std::string> json_path = a.get("--json"), labels_path = a.get("--labels"),
                                   out_dir = a.get("--out");
  if (out_dir && fs::exists(*out_dir) && !fs::is_directory(*out_dir))
    throw IOError("--out: '" + *out_dir + "' exists and is not a directory");

  std::error_code ec;
  check_readable(path);

  auto t0 = std::chrono::steady_clock::now();
  const TriMesh input = read_mesh(path);
  const double load_ms = ms_since(t0);
  t0 = std::chrono::steady_clock::now();
  const Segmentation seg = segment_mesh(input, options);
  const double segment_ms = ms_since(t0);

  // Everything is computed before anything is written, so a failure leaves no partial outputs.
  report::ReportContext ctx;
  ctx.options = options;
  ctx.source = path;
  ctx.load_ms = load_ms;
  ctx.total_ms = segment_ms;
  ctx.violations = check_segmentation(seg);
  const bool need_report = json_path || out_dir;
  const bool need_labels = labels_path || out_dir;
  const std::string report_json = need_report ? report::segmentation_report_json(seg, input, ctx) : "";
  const std::string labels = need_labels ? labels_text(report::polygon_labels(seg, input)) : "";
  std::vector<report::Color> colors;
  std::string png;
  if (out_dir) {
    colors = report::face_colors(seg, report::primitive_colors(seg));
    report::RenderOptions ro;
    if (options.field.kind == FieldKind::Height && options.field.axis) ro.up = options.field.axis;
    png = report::encode_png(report::render_image(seg.mesh, colors, ro));
  }

  std::vector<std::string> written;
  if (json_path) {
    write_file_atomic(*json_path, report_json);
    written.push_back(*json_path);
  }
  if (labels_path) {
    write_file_atomic(*labels_path, labels);
    written.push_back(*labels_path);
  }
  if (out_dir) {
    fs::create_directories(*out_dir, ec);
    if (ec) throw IOError("cannot create directory '" + *out_dir + "': " + ec.message());
    const fs::path dir(*out_dir);
    write_file_atomic((dir / "report.json").string(), report_json);
    write_file_atomic((dir / "labels.txt").string(), labels);
    write_colored_ply((dir / "segmentation.ply").string(), seg.mesh, colors);
    write_file_atomic((dir / "segmentation.png").string(), png);
    for (const char* name : {"report.json", "labels.txt", "segmentation.ply", "segmentation.png"})
      written.push_back((dir / name).string());
  }

  if (!quiet) {
    print_summary(std::cout, "segment", path, input, seg, *ctx.violations, load_ms, segment_ms);
    if (!written.empty()) {
      std::cout << "\n";
      for (size_t i = 0; i < written.size(); ++i)
        std::cout << (i ? "            " : "written     ") << written[i] << "\n";
    }
  }
  return 0;
}

// --- paragraph unwrap --------------------------------------------------------------------------

void unwrap_usage(std::ostream& os) {
  os << "usage: paragraph unwrap MESH --out OUT.obj [options]\n"
        "\n"
        "Segments MESH like 'paragraph segment', parameterizes it (a component as one chart\n"
        "where that keeps the stretch low, else every primitive: cones and bodies to a disk,\n"
        "cylinders cut open to a square, then relaxed), packs the charts into the unit square\n"
        "and writes OUT.obj with one texture coordinate per face corner.\n"
        "\n"
        "segmentation options:\n"
     << kSegmentOptionsHelp
     << "\n"
        "chart options:\n"
        "  --weights KIND     shape-preserving (default) | uniform | mean-value\n"
        "  --disk D           circle (default) | square: domain of cones and bodies (relaxed:\n"
        "                     circle means their conformal flattening, square the square)\n"
        "  --cylinder C       square (default) | rectangle | annulus (relaxed, the square and the\n"
        "                     rectangle both start from the rectangle)\n"
        "  --reduce-stretch   reweight the barycentric maps to lower the stretch\n"
        "  --charts L         auto (default): a component stays one chart when its normalized\n"
        "                     L2 stretch is within the threshold, else one chart per primitive |\n"
        "                     primitives: one chart per primitive | components: one chart per\n"
        "                     component, handles cut along their contours (Figure 15)\n"
        "  --fixed-boundary   keep the paper's fixed domains (circle, square); by default each\n"
        "                     chart is then relaxed with a free boundary, staying injective\n"
        "  --stretch-threshold X\n"
        "                     the normalized L2 stretch aimed at (>= 1, or 0 for off): cone and\n"
        "                     body charts are slit open above it (cones from their tip), charts still\n"
        "                     above it are split along an iso-contour (Section 3.3) or, where no\n"
        "                     contour helps, replaced by disks grown on them if those stretch less,\n"
        "                     and --charts auto keeps components within it whole (default 1.1; 0\n"
        "                     with --fixed-boundary)\n"
        "  --max-splits N     at most N adaptive splits in all (default 16); spent with the atlas\n"
        "                     still above the threshold, its worst charts are grown into disks\n"
        "                     until it is within it (0: neither)\n"
        "  --coarse-charts N  relaxed charts of at least N vertices are mapped as a coarse chart\n"
        "                     of a third as many (at most N) first and refined (default 15000;\n"
        "                     0: always at full size)\n"
        "  --margin X         gap between packed charts, fraction of the atlas side (default 0.005)\n"
        "\n"
        "outputs:\n"
        "  --out FILE.obj     the mesh with UVs: the input's polygons (edges mode) or the split\n"
        "                     triangles (exact mode); required\n"
        "  --json FILE        the JSON report, with charts and atlas totals (docs/report.md)\n"
        "  --svg FILE         the UV layout as SVG, charts colored by primitive type\n"
        "  --png FILE         the UV layout as a 1024x1024 PNG\n"
        "  --quiet            print nothing on success\n"
        "  -h, --help         show this help\n"
        "\n"
        "Files are written atomically, and only after the whole computation succeeded.\n"
        "\n"
        "example:\n"
        "  paragraph unwrap tests/data/fertility.off --out out/demo/unwrap.obj --svg out/demo/uv-layout.svg\n";
}

paragraph::param::AtlasOptions parse_atlas_options(const ParsedArgs& a) {
  using namespace paragraph::param;
  AtlasOptions o;
  if (auto v = a.get("--weights")) {
    if (*v == "uniform") o.chart.weights = WeightKind::Uniform;
    else if (*v == "shape-preserving") o.chart.weights = WeightKind::ShapePreserving;
    else if (*v == "mean-value") o.chart.weights = WeightKind::MeanValue;
    else throw UsageError("--weights expects uniform, shape-preserving or mean-value, got '" + *v + "'");
  }
  if (auto v = a.get("--disk")) {
    if (*v == "circle") o.chart.disk = DiskDomain::Circle;
    else if (*v == "square") o.chart.disk = DiskDomain::Square;
    else throw UsageError("--disk expects circle or square, got '" + *v + "'");
  }
  if (auto v = a.get("--cylinder")) {
    if (*v == "square") o.chart.cylinder = CylinderDomain::Square;
    else if (*v == "rectangle") o.chart.cylinder = CylinderDomain::Rectangle;
    else if (*v == "annulus") o.chart.cylinder = CylinderDomain::Annulus;
    else throw UsageError("--cylinder expects square, rectangle or annulus, got '" + *v + "'");
  }
  o.chart.reduce_stretch = a.has("--reduce-stretch");
  o.chart.relax = !a.has("--fixed-boundary");
  o.layout = ChartLayout::Auto;
  if (auto v = a.get("--charts")) {
    if (*v == "auto") o.layout = ChartLayout::Auto;
    else if (*v == "primitives") o.layout = ChartLayout::Primitives;
    else if (*v == "components") o.layout = ChartLayout::Components;
    else throw UsageError("--charts expects auto, primitives or components, got '" + *v + "'");
  }
  // The paper's fixed domains rarely come within 1.1: there the default is no target.
  o.stretch_threshold = o.chart.relax ? 1.1 : 0.0;
  if (auto v = a.get("--stretch-threshold")) {
    o.stretch_threshold = parse_double("--stretch-threshold", *v, 0.0, 1e9);
    if (o.stretch_threshold > 0 && o.stretch_threshold < 1)
      throw UsageError("--stretch-threshold: normalized stretch is at least 1, so " + *v +
                       " would split every chart; use 0 (off) or a value >= 1");
  }
  if (auto v = a.get("--max-splits")) o.max_splits = parse_int("--max-splits", *v, 0, 100000);
  if (auto v = a.get("--coarse-charts")) o.chart.coarse_chart_vertices = parse_int("--coarse-charts", *v, 0, 1000000000);
  if (auto v = a.get("--margin")) o.pack.margin = parse_double("--margin", *v, 0.0, 0.2);
  return o;
}

bool ends_with_ci(const std::string& s, const std::string& suffix) {
  if (s.size() < suffix.size()) return false;
  for (size_t i = 0; i < suffix.size(); ++i)
    if (std::tolower(static_cast<unsigned char>(s[s.size() - suffix.size() + i])) != suffix[i]) return false;
  return true;
}

void print_atlas_summary(std::ostream& os, const paragraph::param::Atlas& atlas, bool overlaps,
                         const std::vector<std::pair<int, int>>& overlapping) {
  using namespace paragraph;
  std::map<std::string, int> kinds;
  int injective = 0, flipped = 0, degenerate = 0, cuts = 0;
  for (const param::Chart& c : atlas.charts) {
    ++kinds[std::string(param::chart_kind(c)) + " -> " + c.domain];
    injective += c.injectivity.injective();
    flipped += c.injectivity.flipped;
    degenerate += c.injectivity.degenerate;
    cuts += static_cast<int>(c.cuts.size());
  }
  os << "\ncharts      " << atlas.charts.size() << ":";
  bool first = true;
  for (const auto& [k, n] : kinds) {
    os << (first ? " " : ", ") << n << " " << k;
    first = false;
  }
  os << "\n            injective " << injective << "/" << atlas.charts.size() << ", "
     << plural(flipped, "flipped triangle") << ", " << plural(degenerate, "degenerate triangle") << ", "
     << plural(cuts, "cut") << "\n";
  const param::DistortionReport& t = atlas.total;
  os << "\natlas       stretch L2 " << fmt("%.4g", t.l2_normalized) << ", Linf " << fmt("%.4g", t.linf_normalized)
     << " (normalized, 1 = isometric; raw " << fmt("%.4g", t.l2) << ", " << fmt("%.4g", t.linf) << ")\n";
  os << "            angle distortion " << fmt("%.4g", t.angle_distortion) << ", area distortion "
     << fmt("%.4g", t.area_distortion) << ", uv area " << fmt("%.3g", t.area_uv) << " of the unit square\n";
  os << "            flipped " << t.flipped << ", degenerate " << t.degenerate << ", overlaps: "
     << (overlaps ? "YES" : "none");
  if (overlaps) {
    os << " (charts";
    for (size_t i = 0; i < overlapping.size() && i < 8; ++i)
      os << " " << overlapping[i].first << "/" << overlapping[i].second;
    if (overlapping.size() > 8) os << " ...";
    os << ")";
  }
  os << ", " << plural(atlas.seam_edges.size(), "seam edge") << "\n";

  constexpr size_t kMaxRows = 40;
  char line[192];
  std::snprintf(line, sizeof line, "   %5s %5s  %-9s %-9s %8s %9s %9s %7s %4s %4s\n", "chart", "prim", "type",
                "domain", "faces", "L2n", "Linf_n", "flipped", "inj", "cuts");
  os << "\n" << line;
  for (size_t i = 0; i < atlas.charts.size() && i < kMaxRows; ++i) {
    const param::Chart& c = atlas.charts[i];
    std::snprintf(line, sizeof line, "   %5zu %5d  %-9s %-9s %8d %9.4g %9.4g %7d %4s %4zu\n", i, c.primitive,
                  param::chart_kind(c), c.domain.c_str(), c.mesh.num_faces(), c.distortion.l2_normalized,
                  c.distortion.linf_normalized, c.distortion.flipped, c.injectivity.injective() ? "yes" : "NO",
                  c.cuts.size());
    os << line;
  }
  if (atlas.charts.size() > kMaxRows) os << "   ... " << atlas.charts.size() - kMaxRows << " more (see the JSON report)\n";
  std::vector<std::string> notes = atlas.notes;
  for (size_t i = 0; i < atlas.charts.size(); ++i)
    for (const std::string& n : atlas.charts[i].notes) notes.push_back("chart " + std::to_string(i) + ": " + n);
  if (!notes.empty()) {
    os << "\natlas notes\n";
    for (const std::string& n : notes) os << "  - " << n << "\n";
  }
  os << "\ntimings     param " << fmt("%.1f", atlas.param_ms) << " ms, pack " << fmt("%.1f", atlas.pack_ms) << " ms\n";
}

// Creates the parent directory of an output file (after everything is computed).
void make_parent_dir(const std::string& path) {
  const fs::path parent = fs::path(path).parent_path();
  if (parent.empty()) return;
  std::error_code ec;
  fs::create_directories(parent, ec);
  if (ec) throw paragraph::IOError("cannot create directory '" + parent.string() + "': " + ec.message());
}

int run_unwrap(const std::vector<std::string>& args) {
  using namespace paragraph;
  const ParsedArgs a = parse_args(args,
                                  concat(kSegmentValued, {"--out", "--svg", "--png", "--weights", "--disk",
                                                          "--cylinder", "--charts", "--stretch-threshold",
                                                          "--max-splits", "--coarse-charts", "--margin"}),
                                  {"--reduce-stretch", "--fixed-boundary", "--quiet", "--help"});
  if (a.has("--help")) {
    unwrap_usage(std::cout);
    return 0;
  }
  const std::string path = mesh_argument(a, "unwrap");
  const SegmentOptions seg_options = parse_segment_options(a);
  const param::AtlasOptions atlas_options = parse_atlas_options(a);
  const std::optional<std::string> out_path = a.get("--out");
  if (!out_path) throw UsageError("unwrap: --out OUT.obj is required");
  if (!ends_with_ci(*out_path, ".obj")) throw UsageError("--out expects a file name ending in .obj, got '" + *out_path + "'");
  const std::optional<std::string> json_path = a.get("--json"), labels_path = a.get("--labels"),
                                   svg_path = a.get("--svg"), png_path = a.get("--png");
  {
    std::vector<std::string> outs;
    for (const auto& o : {out_path, json_path, labels_path, svg_path, png_path})
      if (o) outs.push_back(fs::absolute(*o).lexically_normal().string());
    std::sort(outs.begin(), outs.end());
    if (std::adjacent_find(outs.begin(), outs.end()) != outs.end())
      throw UsageError("unwrap: two outputs name the same file");
    for (const auto& o : {out_path, json_path, labels_path, svg_path, png_path})
      if (o && fs::is_directory(*o)) throw IOError("cannot write '" + *o + "': it is a directory");
  }
  const bool quiet = a.has("--quiet");
  check_readable(path);

  const auto t_start = std::chrono::steady_clock::now();
  auto t0 = t_start;
  const TriMesh input = read_mesh(path);
  const double load_ms = ms_since(t0);
  t0 = std::chrono::steady_clock::now();
  Segmentation seg = segment_mesh(input, seg_options);
  const double segment_ms = ms_since(t0);
  const param::Atlas atlas = param::build_atlas(seg, atlas_options);

  // Everything is computed before anything is written, so a failure leaves no partial outputs.
  std::vector<std::vector<int>> chart_faces;
  for (const param::Chart& c : atlas.charts) chart_faces.push_back(c.face_source);
  std::vector<std::pair<int, int>> overlapping;
  const bool overlaps = param::atlas_overlaps(atlas.corner_uv, chart_faces, &overlapping);

  report::UvObjStats obj_stats;
  const std::string obj = seg_options.boundary == BoundaryMode::Exact
                              ? report::uv_obj_triangles(seg, atlas, &obj_stats)
                              : report::uv_obj_polygons(seg, input, atlas, &obj_stats);
  const double total_ms = ms_since(t_start);

  std::vector<std::string> written{*out_path};
  for (const auto& o : {json_path, labels_path, svg_path, png_path})
    if (o) written.push_back(*o);

  report::UnwrapReportContext ctx;
  ctx.segmentation.options = seg_options;
  ctx.segmentation.source = path;
  ctx.segmentation.load_ms = load_ms;
  ctx.segmentation.total_ms = total_ms;
  ctx.segmentation.violations = check_segmentation(seg);
  ctx.options = atlas_options;
  ctx.overlaps = overlaps;
  ctx.overlapping_charts = overlapping;
  ctx.outputs = written;
  const std::string report_json = json_path ? report::unwrap_report_json(seg, input, atlas, ctx) : "";
  const std::string labels = labels_path ? labels_text(report::polygon_labels(seg, input)) : "";
  std::string svg, png;
  if (svg_path || png_path) {
    const report::UvLayout layout = report::make_uv_layout(seg, atlas);
    if (svg_path) svg = report::layout_svg(layout);
    if (png_path) png = report::encode_png(report::layout_image(layout));
  }

  make_parent_dir(*out_path);
  write_file_atomic(*out_path, obj);
  if (json_path) {
    make_parent_dir(*json_path);
    write_file_atomic(*json_path, report_json);
  }
  if (labels_path) {
    make_parent_dir(*labels_path);
    write_file_atomic(*labels_path, labels);
  }
  if (svg_path) {
    make_parent_dir(*svg_path);
    write_file_atomic(*svg_path, svg);
  }
  if (png_path) {
    make_parent_dir(*png_path);
    write_file_atomic(*png_path, png);
  }

  if (!quiet) {
    print_summary(std::cout, "unwrap", path, input, seg, *ctx.segmentation.violations, load_ms, segment_ms);
    print_atlas_summary(std::cout, atlas, overlaps, overlapping);
    std::cout << "            total " << fmt("%.1f", total_ms) << " ms\n\n";
    std::cout << "obj         " << plural(obj_stats.faces, "face") << " ("
              << (seg_options.boundary == BoundaryMode::Exact ? "segmented triangles" : "input polygons") << "), "
              << plural(obj_stats.vertices, "vertex", "vertices") << ", " << obj_stats.uvs << " vt\n";
    if (obj_stats.polygons_written_as_triangles)
      std::cout << "            " << plural(obj_stats.polygons_written_as_triangles, "polygon")
                << " written as triangles (no outline, or read back it would split into other triangles)\n";
    if (obj_stats.polygons_split_by_seams)
      std::cout << "            " << plural(obj_stats.polygons_split_by_seams, "polygon")
                << " written as triangles (a chart seam runs through them)\n";
    std::cout << "\n";
    for (size_t i = 0; i < written.size(); ++i)
      std::cout << (i ? "            " : "written     ") << written[i] << "\n";
  }
  return 0;
}

// --- The command table -------------------------------------------------------------------------

struct Command {
  const char* name;
  const char* summary;
  void (*usage)(std::ostream&);
  int (*run)(const std::vector<std::string>& args);
};

const Command kCommands[] = {
    {"segment", "segment a mesh into cones, cylinders and bodies (Extended Reeb graph)", segment_usage,
     run_segment},
    {"unwrap", "segment, parameterize and pack a mesh into a UV atlas (OBJ, report, layout)", unwrap_usage,
     run_unwrap},
};

void main_usage(std::ostream& os) {
  os << "usage: paragraph COMMAND [options]\n"
        "\n"
        "Graph-based parameterization of triangle meshes of arbitrary genus (Patane et al.).\n"
        "\n"
        "commands:\n";
  for (const Command& c : kCommands) {
    char line[160];
    std::snprintf(line, sizeof line, "  %-10s %s\n", c.name, c.summary);
    os << line;
  }
  os << "\n"
        "options:\n"
        "  -h, --help     show this help ('paragraph COMMAND --help' for a command's options)\n"
        "  --version      print the version\n"
        "\n"
        "exit status: 0 success, 1 bad input or failed computation, 2 usage error\n";
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  const Command* command = nullptr;
  try {
    if (args.empty()) {
      main_usage(std::cerr);
      return 2;
    }
    const std::string& name = args[0];
    if (name == "-h" || name == "--help" || name == "help") {
      if (args.size() > 1) {
        for (const Command& c : kCommands)
          if (args[1] == c.name) {
            c.usage(std::cout);
            return 0;
          }
        throw UsageError("unknown command '" + args[1] + "'");
      }
      main_usage(std::cout);
      return 0;
    }
    if (name == "--version") {
      std::cout << "paragraph " << kVersion << "\n";
      return 0;
    }
    for (const Command& c : kCommands)
      if (name == c.name) command = &c;
    if (!command) throw UsageError("unknown command '" + name + "'");
    return command->run(std::vector<std::string>(args.begin() + 1, args.end()));
  } catch (const UsageError& e) {
    std::cerr << "paragraph: error: " << e.what() << "\n";
    std::cerr << "(see 'paragraph " << (command ? std::string(command->name) + " " : std::string()) << "--help')\n";
    return 2;
  } catch (const paragraph::Error& e) {
    std::cerr << "paragraph: error: " << e.what() << "\n";
    return 1;
  } catch (const std::bad_alloc&) {
    std::cerr << "paragraph: error: out of memory\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "paragraph: error: " << e.what() << "\n";
    return 1;
  }
}
