#pragma once
// Machine-readable reports: a small dependency-free JSON writer, the segmentation report
// (format documented in docs/report.md) and the per-primitive color scheme shared by the PLY,
// PNG and Blender outputs.
#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "paragraph/mesh/mesh.h"
#include "paragraph/param/charts.h"
#include "paragraph/segment/segmentation.h"

namespace paragraph::report {

using Color = std::array<unsigned char, 3>;

// Returns s as a JSON string literal, quotes included: '"' and '\\' escaped, control characters
// as \n, \t, ... or \u00XX. Bytes >= 0x80 are copied (UTF-8 passes through unchanged).
std::string json_quote(std::string_view s);

// Streaming writer with automatic commas and indentation. Usage:
//   JsonWriter w; w.begin_object(); w.key("n").value(3); w.end_object(); w.str();
// Non-finite doubles are written as null (JSON has no NaN or infinity). Misuse (a value where a
// key is required, unbalanced end_*) throws std::logic_error; library callers never misuse it.
class JsonWriter {
 public:
  explicit JsonWriter(int indent = 2) : indent_(indent) {}

  JsonWriter& begin_object();
  JsonWriter& end_object();
  JsonWriter& begin_array();
  JsonWriter& end_array();
  JsonWriter& key(std::string_view name);

  JsonWriter& value(double v);
  JsonWriter& value(int v);
  JsonWriter& value(long long v);
  JsonWriter& value(bool v);
  JsonWriter& value(std::string_view v);
  JsonWriter& value(const char* v) { return value(std::string_view(v)); }
  JsonWriter& value(const std::string& v) { return value(std::string_view(v)); }
  JsonWriter& null();

  // Arrays written on one line, for short numeric lists.
  JsonWriter& array(const std::vector<int>& values);
  JsonWriter& array(const std::vector<double>& values);

  // The document; complete once every begin_* has been closed.
  const std::string& str() const { return out_; }
  bool complete() const { return stack_.empty() && !out_.empty(); }

 private:
  struct Level {
    bool is_object = false;
    bool empty = true;
    bool has_key = false;  // objects only: a key was written and awaits its value
  };
  void before_value();
  void newline();

  int indent_;
  std::string out_;
  std::vector<Level> stack_;
};

// What the caller knows that the Segmentation does not: the options it passed, the file and
// its load time, and the wall-clock total.
struct ReportContext {
  std::optional<SegmentOptions> options;
  std::string source;          // input file path, if any
  double load_ms = -1;         // < 0: not reported
  double total_ms = -1;        // < 0: sum of the stage timings
  // check_segmentation's result when the caller already has it; computed here otherwise.
  std::optional<std::vector<std::string>> violations;
};

// The segmentation report (docs/report.md): mesh statistics, Reeb graphs, primitives, their
// adjacency, notes, timings and options. `input` is the mesh given to segment_mesh (its polygon
// ids give the input face count).
std::string segmentation_report_json(const Segmentation& segmentation, const TriMesh& input,
                                     const ReportContext& context = {});

// What the caller of build_atlas knows besides the atlas: the segmentation context, the atlas
// options, and the overlap check if it already ran it (param::atlas_overlaps; run here otherwise).
struct UnwrapReportContext {
  ReportContext segmentation;               // total_ms: wall clock of segmentation + atlas
  std::optional<param::AtlasOptions> options;
  std::optional<bool> overlaps;
  std::vector<std::pair<int, int>> overlapping_charts;
  std::vector<std::string> outputs;         // files written beside the report (OBJ, SVG, PNG)
};

// The unwrap report (docs/report.md): every key of the segmentation report, plus `charts` (one
// object per chart), `atlas` (totals over the packed atlas), `param` / `pack` timings and the
// atlas options. `segmentation` is the one build_atlas was given (after its adaptive splits).
std::string unwrap_report_json(const Segmentation& segmentation, const TriMesh& input,
                               const param::Atlas& atlas, const UnwrapReportContext& context = {});

// One color per primitive, indexed by primitive id: hue family by type (cones warm, cylinders
// green/teal, bodies blue/purple), distinct within a family. Deterministic.
std::vector<Color> primitive_colors(const Segmentation& segmentation);

// Per face of segmentation.mesh: the color of its primitive (grey for an unassigned face).
std::vector<Color> face_colors(const Segmentation& segmentation,
                               const std::vector<Color>& primitive_colors);

// The primitive of every input polygon (TriMesh::polygon_of), in polygon-id order: the primitive
// holding most of the polygon's area (a quad may be split by a contour), -1 for a polygon id
// with no triangle. `split_polygons`, if given, receives how many polygons span two or more
// primitives.
std::vector<int> polygon_labels(const Segmentation& segmentation, const TriMesh& input,
                                int* split_polygons = nullptr);

// Number of distinct polygon ids of a mesh (its face count in the input file).
int polygon_count(const TriMesh& mesh);

}  // namespace paragraph::report
