#include "paragraph/report/json.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <stdexcept>
#include <unordered_map>

#include <Eigen/Geometry>

#include "paragraph/mesh/geometry.h"

namespace paragraph::report {

// --- JSON writer -----------------------------------------------------------------------------

std::string json_quote(std::string_view s) {
  std::string out;
  out.reserve(s.size() + 2);
  out.push_back('"');
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\b': out += "\\b"; break;
      case '\f': out += "\\f"; break;
      case '\n': out += "\\n"; break;
      case '\r': out += "\\r"; break;
      case '\t': out += "\\t"; break;
      default:
        if (c < 0x20 || c == 0x7f) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", c);
          out += buf;
        } else {
          out.push_back(ch);
        }
    }
  }
  out.push_back('"');
  return out;
}

void JsonWriter::newline() {
  if (indent_ <= 0) return;
  out_.push_back('\n');
  out_.append(stack_.size() * static_cast<size_t>(indent_), ' ');
}

void JsonWriter::before_value() {
  if (stack_.empty()) {
    if (!out_.empty()) throw std::logic_error("JsonWriter: a second top-level value");
    return;
  }
  Level& top = stack_.back();
  if (top.is_object) {
    if (!top.has_key) throw std::logic_error("JsonWriter: value in an object without a key");
    top.has_key = false;
    return;
  }
  if (!top.empty) out_.push_back(',');
  top.empty = false;
  newline();
}

JsonWriter& JsonWriter::key(std::string_view name) {
  if (stack_.empty() || !stack_.back().is_object || stack_.back().has_key)
    throw std::logic_error("JsonWriter: key outside an object");
  Level& top = stack_.back();
  if (!top.empty) out_.push_back(',');
  top.empty = false;
  top.has_key = true;
  newline();
  out_ += json_quote(name);
  out_ += indent_ > 0 ? ": " : ":";
  return *this;
}

JsonWriter& JsonWriter::begin_object() {
  before_value();
  out_.push_back('{');
  stack_.push_back({true, true, false});
  return *this;
}

JsonWriter& JsonWriter::end_object() {
  if (stack_.empty() || !stack_.back().is_object || stack_.back().has_key)
    throw std::logic_error("JsonWriter: unbalanced end_object");
  const bool empty = stack_.back().empty;
  stack_.pop_back();
  if (!empty) newline();
  out_.push_back('}');
  return *this;
}

JsonWriter& JsonWriter::begin_array() {
  before_value();
  out_.push_back('[');
  stack_.push_back({false, true, false});
  return *this;
}

JsonWriter& JsonWriter::end_array() {
  if (stack_.empty() || stack_.back().is_object)
    throw std::logic_error("JsonWriter: unbalanced end_array");
  const bool empty = stack_.back().empty;
  stack_.pop_back();
  if (!empty) newline();
  out_.push_back(']');
  return *this;
}

static std::string format_double(double v) {
  if (!std::isfinite(v)) return "null";
  if (v == std::floor(v) && std::fabs(v) < 1e15) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.1f", v);
    return buf;
  }
  // Shortest of %.15g / %.17g that round-trips.
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.15g", v);
  if (std::strtod(buf, nullptr) != v) std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

JsonWriter& JsonWriter::value(double v) {
  before_value();
  out_ += format_double(v);
  return *this;
}

JsonWriter& JsonWriter::value(int v) { return value(static_cast<long long>(v)); }

JsonWriter& JsonWriter::value(long long v) {
  before_value();
  out_ += std::to_string(v);
  return *this;
}

JsonWriter& JsonWriter::value(bool v) {
  before_value();
  out_ += v ? "true" : "false";
  return *this;
}

JsonWriter& JsonWriter::value(std::string_view v) {
  before_value();
  out_ += json_quote(v);
  return *this;
}

JsonWriter& JsonWriter::null() {
  before_value();
  out_ += "null";
  return *this;
}

JsonWriter& JsonWriter::array(const std::vector<int>& values) {
  before_value();
  out_.push_back('[');
  for (size_t i = 0; i < values.size(); ++i) {
    if (i) out_ += ", ";
    out_ += std::to_string(values[i]);
  }
  out_.push_back(']');
  return *this;
}

JsonWriter& JsonWriter::array(const std::vector<double>& values) {
  before_value();
  out_.push_back('[');
  for (size_t i = 0; i < values.size(); ++i) {
    if (i) out_ += ", ";
    out_ += format_double(values[i]);
  }
  out_.push_back(']');
  return *this;
}

// --- Labels and colors -------------------------------------------------------------------------

int polygon_count(const TriMesh& mesh) {
  if (mesh.polygon_ids.size() == 0) return mesh.num_faces();
  std::vector<int> ids(mesh.polygon_ids.data(), mesh.polygon_ids.data() + mesh.polygon_ids.size());
  std::sort(ids.begin(), ids.end());
  return static_cast<int>(std::unique(ids.begin(), ids.end()) - ids.begin());
}

std::vector<int> polygon_labels(const Segmentation& seg, const TriMesh& input, int* split_polygons) {
  int max_id = -1;
  for (int t = 0; t < input.num_faces(); ++t) max_id = std::max(max_id, input.polygon_of(t));
  std::vector<int> labels(static_cast<size_t>(max_id + 1), -1);
  std::vector<double> best_area(labels.size(), -1.0);
  int split = 0;

  // Area of each (polygon, primitive) pair. Most polygons touch one primitive, so a small
  // per-polygon list beats a map.
  std::vector<std::vector<std::pair<int, double>>> shares(labels.size());
  const int nf = seg.mesh.num_faces();
  for (int f = 0; f < nf; ++f) {
    const int src = f < static_cast<int>(seg.source_face.size()) ? seg.source_face[f] : f;
    if (src < 0 || src >= input.num_faces()) continue;
    const int poly = input.polygon_of(src);
    if (poly < 0 || poly > max_id) continue;
    const int prim = f < static_cast<int>(seg.primitive_of_face.size()) ? seg.primitive_of_face[f] : -1;
    const double area = triangle_area(seg.mesh, f);
    auto& list = shares[static_cast<size_t>(poly)];
    auto it = std::find_if(list.begin(), list.end(), [&](const auto& p) { return p.first == prim; });
    if (it == list.end()) list.emplace_back(prim, area);
    else it->second += area;
  }
  for (size_t p = 0; p < shares.size(); ++p) {
    const auto& list = shares[p];
    if (list.empty()) continue;
    if (list.size() > 1) ++split;
    for (const auto& [prim, area] : list) {
      // Ties (and zero areas) go to the smaller primitive id, so labels are deterministic.
      if (area > best_area[p] || (area == best_area[p] && prim < labels[p])) {
        best_area[p] = area;
        labels[p] = prim;
      }
    }
  }
  if (split_polygons) *split_polygons = split;
  return labels;
}

static Color hsv_to_rgb(double h, double s, double v) {
  h = std::fmod(h, 360.0);
  if (h < 0) h += 360.0;
  const double c = v * s;
  const double x = c * (1 - std::fabs(std::fmod(h / 60.0, 2.0) - 1));
  const double m = v - c;
  double r = 0, g = 0, b = 0;
  if (h < 60) { r = c; g = x; }
  else if (h < 120) { r = x; g = c; }
  else if (h < 180) { g = c; b = x; }
  else if (h < 240) { g = x; b = c; }
  else if (h < 300) { r = x; b = c; }
  else { r = c; b = x; }
  auto to_byte = [](double t) {
    return static_cast<unsigned char>(std::lround(std::clamp(t, 0.0, 1.0) * 255.0));
  };
  return {to_byte(r + m), to_byte(g + m), to_byte(b + m)};
}

std::vector<Color> primitive_colors(const Segmentation& seg) {
  int max_id = -1;
  for (const Primitive& p : seg.primitives) max_id = std::max(max_id, p.id);
  std::vector<Color> colors(static_cast<size_t>(max_id + 1), Color{160, 160, 160});
  // Hue ranges (degrees) per type; the i-th primitive of a type takes the golden-ratio sequence
  // inside its range, and alternates saturation/value so neighbours in the sequence differ.
  struct Family { double lo, hi; };
  const Family cone{0.0, 50.0}, cylinder{95.0, 185.0}, body{215.0, 295.0};
  int counter[3] = {0, 0, 0};
  std::vector<const Primitive*> ordered;
  for (const Primitive& p : seg.primitives) ordered.push_back(&p);
  std::sort(ordered.begin(), ordered.end(), [](auto* a, auto* b) { return a->id < b->id; });
  constexpr double golden = 0.6180339887498949;
  for (const Primitive* p : ordered) {
    if (p->id < 0) continue;
    const int t = p->type == PrimitiveType::Cone ? 0 : p->type == PrimitiveType::Cylinder ? 1 : 2;
    const Family& fam = t == 0 ? cone : t == 1 ? cylinder : body;
    const int i = counter[t]++;
    const double u = std::fmod(0.5 + i * golden, 1.0);
    const double hue = fam.lo + u * (fam.hi - fam.lo);
    const double sat = (i % 3 == 0) ? 0.70 : (i % 3 == 1) ? 0.52 : 0.85;
    const double val = (i % 2 == 0) ? 0.92 : 0.74;
    colors[static_cast<size_t>(p->id)] = hsv_to_rgb(hue, sat, val);
  }
  return colors;
}

std::vector<Color> face_colors(const Segmentation& seg, const std::vector<Color>& prim_colors) {
  std::vector<Color> out(static_cast<size_t>(seg.mesh.num_faces()), Color{160, 160, 160});
  for (size_t f = 0; f < out.size() && f < seg.primitive_of_face.size(); ++f) {
    const int p = seg.primitive_of_face[f];
    if (p >= 0 && p < static_cast<int>(prim_colors.size())) out[f] = prim_colors[static_cast<size_t>(p)];
  }
  return out;
}

// --- The segmentation report ------------------------------------------------------------------

static void write_vector3(JsonWriter& w, const Eigen::Vector3d& v) {
  w.array(std::vector<double>{v.x(), v.y(), v.z()});
}

static void write_options(JsonWriter& w, const SegmentOptions& o) {
  w.begin_object();
  w.key("field").value(to_string(o.field.kind));
  w.key("axis");
  if (o.field.axis) write_vector3(w, *o.field.axis); else w.null();
  w.key("center");
  if (o.field.center) write_vector3(w, *o.field.center); else w.null();
  w.key("sources").array(o.field.sources);
  w.key("base_points").value(o.field.base_points);
  w.key("levels").value(o.levels);
  w.key("boundary").value(o.boundary == BoundaryMode::Exact ? "exact" : "edges");
  w.key("max_refinement_depth").value(o.max_refinement_depth);
  w.end_object();
}

// Every key of the segmentation report after `source`, into the open top-level object. With an
// atlas, timings_ms also gets the param and pack stages.
static void write_segmentation_keys(JsonWriter& w, const Segmentation& seg, const TriMesh& input,
                                    const ReportContext& context, const param::Atlas* atlas) {

  // mesh
  int genus_total = 0, boundary_total = 0;
  std::vector<int> genus_per_component;
  for (const ComponentSummary& c : seg.components) {
    genus_per_component.push_back(c.genus);
    genus_total += c.genus;
    boundary_total += c.boundary_loops;
  }
  w.key("mesh").begin_object();
  w.key("vertices").value(input.num_vertices());
  w.key("faces").value(polygon_count(input));
  w.key("triangles").value(input.num_faces());
  w.key("segmented_vertices").value(seg.mesh.num_vertices());
  w.key("segmented_triangles").value(seg.mesh.num_faces());
  w.key("components").value(static_cast<int>(seg.components.size()));
  w.key("boundary_loops").value(boundary_total);
  w.key("genus").begin_object();
  w.key("per_component").array(genus_per_component);
  w.key("total").value(genus_total);
  w.end_object();
  w.key("reoriented_faces").value(seg.reoriented_faces);
  w.end_object();

  // reeb
  int nodes_total = 0, arcs_total = 0, cycles_total = 0;
  for (const ComponentSummary& c : seg.components) {
    nodes_total += static_cast<int>(c.reeb.nodes.size());
    arcs_total += static_cast<int>(c.reeb.arcs.size());
    cycles_total += c.reeb.cycles;
  }
  w.key("reeb").begin_object();
  w.key("nodes").value(nodes_total);
  w.key("arcs").value(arcs_total);
  w.key("cycles").value(cycles_total);
  w.key("cycles_equal_genus").value(cycles_total == genus_total);
  std::map<std::string, int> kinds_total;
  for (const ComponentSummary& c : seg.components)
    for (const reeb::ReebNode& n : c.reeb.nodes) ++kinds_total[reeb::to_string(n.kind)];
  w.key("nodes_by_kind").begin_object();
  for (const auto& [k, n] : kinds_total) w.key(k).value(n);
  w.end_object();
  w.key("components").begin_array();
  for (const ComponentSummary& c : seg.components) {
    w.begin_object();
    w.key("component").value(c.component);
    w.key("vertices").value(c.vertices);
    w.key("faces").value(c.faces);
    w.key("genus").value(c.genus);
    w.key("boundary_loops").value(c.boundary_loops);
    w.key("levels").array(c.levels);
    w.key("regions").value(static_cast<int>(c.reeb.regions.size()));
    w.key("cycles").value(c.reeb.cycles);
    w.key("nodes").begin_array();
    for (size_t i = 0; i < c.reeb.nodes.size(); ++i) {
      const reeb::ReebNode& n = c.reeb.nodes[i];
      w.begin_object();
      w.key("id").value(static_cast<int>(i));
      w.key("kind").value(reeb::to_string(n.kind));
      w.key("region").value(n.region);
      if (n.region >= 0 && n.region < static_cast<int>(c.reeb.regions.size())) {
        const reeb::Region& r = c.reeb.regions[static_cast<size_t>(n.region)];
        w.key("faces").value(static_cast<int>(r.faces.size()));
        w.key("loops").value(static_cast<int>(r.loops.size()));
        w.key("f_min").value(r.f_min);
        w.key("f_max").value(r.f_max);
      }
      w.end_object();
    }
    w.end_array();
    w.key("arcs").begin_array();
    for (const reeb::ReebArc& a : c.reeb.arcs) {
      w.begin_object();
      w.key("a").value(a.node_a);
      w.key("b").value(a.node_b);
      w.key("regions").value(static_cast<int>(a.regions.size()));
      w.end_object();
    }
    w.end_array();
    w.key("primitives").array(c.primitives);
    w.end_object();
  }
  w.end_array();
  w.end_object();

  // primitives
  int counts[3] = {0, 0, 0};
  for (const Primitive& p : seg.primitives)
    ++counts[p.type == PrimitiveType::Cone ? 0 : p.type == PrimitiveType::Cylinder ? 1 : 2];
  w.key("primitive_counts").begin_object();
  w.key("cone").value(counts[0]);
  w.key("cylinder").value(counts[1]);
  w.key("body").value(counts[2]);
  w.key("total").value(static_cast<int>(seg.primitives.size()));
  w.end_object();
  w.key("primitives").begin_array();
  for (const Primitive& p : seg.primitives) {
    w.begin_object();
    w.key("id").value(p.id);
    w.key("component").value(p.component);
    w.key("type").value(to_string(p.type));
    w.key("faces").value(static_cast<int>(p.faces.size()));
    w.key("boundary_loops").value(static_cast<int>(p.loops.size()));
    w.key("loops").array(p.loops);
    w.key("genus").value(p.genus);
    w.key("area").value(p.area);
    w.key("barycenter");
    write_vector3(w, p.barycenter);
    w.key("regions").value(static_cast<int>(p.regions.size()));
    w.end_object();
  }
  w.end_array();

  // adjacency (shape graph arcs) and mesh-boundary loops
  w.key("adjacency").begin_array();
  for (const BoundaryLoop& l : seg.loops) {
    if (l.primitive_b < 0) continue;
    w.begin_object();
    w.key("a").value(l.primitive_a);
    w.key("b").value(l.primitive_b);
    w.key("loop").value(l.id);
    w.key("loop_vertices").value(static_cast<int>(l.vertices.size()));
    w.key("mean_f").value(l.mean_f);
    w.end_object();
  }
  w.end_array();
  w.key("boundary_loops").begin_array();
  for (const BoundaryLoop& l : seg.loops) {
    if (l.primitive_b >= 0) continue;
    w.begin_object();
    w.key("loop").value(l.id);
    w.key("primitive").value(l.primitive_a);
    w.key("loop_vertices").value(static_cast<int>(l.vertices.size()));
    w.key("mean_f").value(l.mean_f);
    w.end_object();
  }
  w.end_array();

  // labels of the input polygons
  int split = 0;
  polygon_labels(seg, input, &split);
  w.key("split_polygons").value(split);

  w.key("notes").begin_array();
  for (const std::string& n : seg.notes) w.value(n);
  w.end_array();

  w.key("violations").begin_array();
  for (const std::string& v : context.violations ? *context.violations : check_segmentation(seg)) w.value(v);
  w.end_array();

  const StageTimings& t = seg.timings;
  const double stage_sum = t.validate_ms + t.field_ms + t.reeb_ms + t.primitives_ms;
  w.key("timings_ms").begin_object();
  if (context.load_ms >= 0) w.key("load").value(context.load_ms);
  w.key("validate").value(t.validate_ms);
  w.key("field").value(t.field_ms);
  w.key("reeb").value(t.reeb_ms);
  w.key("primitives").value(t.primitives_ms);
  if (atlas) {
    w.key("param").value(atlas->param_ms);
    w.key("pack").value(atlas->pack_ms);
  }
  const double atlas_sum = atlas ? atlas->param_ms + atlas->pack_ms : 0.0;
  w.key("total").value(context.total_ms >= 0 ? context.total_ms : stage_sum + atlas_sum);
  w.end_object();

  w.key("options");
  if (context.options) write_options(w, *context.options); else w.null();
}

std::string segmentation_report_json(const Segmentation& seg, const TriMesh& input,
                                     const ReportContext& context) {
  JsonWriter w;
  w.begin_object();
  w.key("format").value("paragraph-segmentation-report");
  w.key("version").value(1);
  if (!context.source.empty()) w.key("source").value(context.source);
  write_segmentation_keys(w, seg, input, context, nullptr);
  w.end_object();
  std::string out = w.str();
  out.push_back('\n');
  return out;
}

// --- The unwrap report ----------------------------------------------------------------------------

static void write_distortion(JsonWriter& w, const param::DistortionReport& d) {
  w.key("l2").value(d.l2);
  w.key("linf").value(d.linf);
  w.key("l2_normalized").value(d.l2_normalized);
  w.key("linf_normalized").value(d.linf_normalized);
  w.key("area_3d").value(d.area_3d);
  w.key("area_uv").value(d.area_uv);
  w.key("angle_distortion").value(d.angle_distortion);
  w.key("area_distortion").value(d.area_distortion);
  w.key("flipped").value(d.flipped);
  w.key("degenerate").value(d.degenerate);
}

std::string unwrap_report_json(const Segmentation& seg, const TriMesh& input, const param::Atlas& atlas,
                               const UnwrapReportContext& context) {
  std::vector<std::vector<int>> chart_faces;
  for (const param::Chart& c : atlas.charts) chart_faces.push_back(c.face_source);
  std::vector<std::pair<int, int>> pairs = context.overlapping_charts;
  const bool overlaps = context.overlaps ? *context.overlaps : param::atlas_overlaps(atlas.corner_uv, chart_faces, &pairs);

  JsonWriter w;
  w.begin_object();
  w.key("format").value("paragraph-unwrap-report");
  w.key("version").value(1);
  if (!context.segmentation.source.empty()) w.key("source").value(context.segmentation.source);
  w.key("outputs").begin_array();
  for (const std::string& o : context.outputs) w.value(o);
  w.end_array();
  write_segmentation_keys(w, seg, input, context.segmentation, &atlas);

  w.key("charts").begin_array();
  for (size_t i = 0; i < atlas.charts.size(); ++i) {
    const param::Chart& c = atlas.charts[i];
    w.begin_object();
    w.key("id").value(static_cast<int>(i));
    w.key("primitive").value(c.primitive);
    w.key("type").value(param::chart_kind(c));
    w.key("domain").value(c.domain);
    w.key("faces").value(c.mesh.num_faces());
    w.key("vertices").value(c.mesh.num_vertices());
    write_distortion(w, c.distortion);
    w.key("injective").value(c.injectivity.injective());
    w.key("boundary_simple").value(c.injectivity.boundary_simple);
    w.key("cuts").value(static_cast<int>(c.cuts.size()));
    w.key("notes").begin_array();
    for (const std::string& n : c.notes) w.value(n);
    w.end_array();
    w.end_object();
  }
  w.end_array();

  int flipped = 0, degenerate = 0, injective = 0;
  for (const param::Chart& c : atlas.charts) {
    flipped += c.injectivity.flipped;
    degenerate += c.injectivity.degenerate;
    injective += c.injectivity.injective();
  }
  w.key("atlas").begin_object();
  write_distortion(w, atlas.total);
  w.key("charts").value(static_cast<int>(atlas.charts.size()));
  w.key("injective_charts").value(injective);
  w.key("chart_flipped").value(flipped);
  w.key("chart_degenerate").value(degenerate);
  w.key("seam_edges").value(static_cast<int>(atlas.seam_edges.size()));
  w.key("overlaps").value(overlaps);
  w.key("overlapping_charts").begin_array();
  for (const auto& [a, b] : pairs) w.array(std::vector<int>{a, b});
  w.end_array();
  w.key("notes").begin_array();
  for (const std::string& n : atlas.notes) w.value(n);
  w.end_array();
  w.end_object();

  w.key("atlas_options");
  if (context.options) {
    const param::AtlasOptions& o = *context.options;
    w.begin_object();
    w.key("weights").value(param::to_string(o.chart.weights));
    w.key("disk").value(param::to_string(o.chart.disk));
    w.key("cylinder").value(param::to_string(o.chart.cylinder));
    w.key("center_critical_point").value(o.chart.center_critical_point);
    w.key("reduce_stretch").value(o.chart.reduce_stretch);
    w.key("relax").value(o.chart.relax);
    w.key("charts").value(param::to_string(o.layout));
    w.key("reduction_iterations").value(o.chart.reduction.iterations);
    w.key("stretch_threshold").value(o.stretch_threshold);
    w.key("max_splits").value(o.max_splits);
    w.key("coarse_chart_vertices").value(o.chart.coarse_chart_vertices);
    w.key("margin").value(o.pack.margin);
    w.key("rotate").value(o.pack.rotate);
    w.end_object();
  } else {
    w.null();
  }
  w.end_object();
  std::string out = w.str();
  out.push_back('\n');
  return out;
}

}  // namespace paragraph::report
