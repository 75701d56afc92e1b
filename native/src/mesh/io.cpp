#include "paragraph/mesh/io.h"

#include <OpenMesh/Core/IO/IOManager.hh>
#include <OpenMesh/Core/IO/importer/BaseImporter.hh>
#include <OpenMesh/Core/IO/reader/OFFReader.hh>
#include <OpenMesh/Core/System/omstream.hh>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cctype>
#include <charconv>
#include <climits>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>
#include <string_view>
#include <system_error>
#include <unordered_map>
#include <vector>

#include "paragraph/errors.h"
#include "paragraph/mesh/triangulate.h"

namespace paragraph {
namespace {

namespace om = OpenMesh;

// Records vertices and polygons as the reader reports them, without building connectivity, so
// that non-manifold or otherwise broken input reaches validate_mesh intact.
class SoupImporter : public om::IO::BaseImporter {
 public:
  std::vector<om::Vec3d> points;
  std::vector<int> corner_start{0};  // polygon p has corners [corner_start[p], corner_start[p+1])
  std::vector<int> corners;

  om::VertexHandle add_vertex(const om::Vec3f& p) override {
    return add_vertex(om::Vec3d(p[0], p[1], p[2]));
  }
  om::VertexHandle add_vertex(const om::Vec3d& p) override {
    points.push_back(p);
    return om::VertexHandle(static_cast<int>(points.size()) - 1);
  }
  om::VertexHandle add_vertex() override { return add_vertex(om::Vec3d(0, 0, 0)); }
  om::HalfedgeHandle add_edge(om::VertexHandle, om::VertexHandle) override {
    return om::HalfedgeHandle();
  }
  om::FaceHandle add_face(const VHandles& indices) override {
    for (const auto& vh : indices) corners.push_back(vh.idx());
    corner_start.push_back(static_cast<int>(corners.size()));
    return om::FaceHandle(static_cast<int>(corner_start.size()) - 2);
  }
  om::FaceHandle add_face(om::HalfedgeHandle) override { return om::FaceHandle(); }
  void set_point(om::VertexHandle vh, const om::Vec3f& p) override {
    if (vh.idx() >= 0 && vh.idx() < static_cast<int>(points.size()))
      points[vh.idx()] = om::Vec3d(p[0], p[1], p[2]);
  }

  // Attributes are not needed.
  void add_face_texcoords(om::FaceHandle, om::VertexHandle, const std::vector<om::Vec2f>&) override {}
  void add_face_texcoords(om::FaceHandle, om::VertexHandle, const std::vector<om::Vec3f>&) override {}
  void set_face_texindex(om::FaceHandle, int) override {}
  void set_halfedge(om::VertexHandle, om::HalfedgeHandle) override {}
  void set_normal(om::VertexHandle, const om::Vec3f&) override {}
  void set_normal(om::VertexHandle, const om::Vec3d&) override {}
  void set_color(om::VertexHandle, const om::Vec3uc&) override {}
  void set_color(om::VertexHandle, const om::Vec4uc&) override {}
  void set_color(om::VertexHandle, const om::Vec3f&) override {}
  void set_color(om::VertexHandle, const om::Vec4f&) override {}
  void set_texcoord(om::VertexHandle, const om::Vec2f&) override {}
  void set_status(om::VertexHandle, const om::Attributes::StatusInfo&) override {}
  void set_next(om::HalfedgeHandle, om::HalfedgeHandle) override {}
  void set_face(om::HalfedgeHandle, om::FaceHandle) override {}
  void request_face_texcoords2D() override {}
  void set_texcoord(om::HalfedgeHandle, const om::Vec2f&) override {}
  void set_texcoord(om::VertexHandle, const om::Vec3f&) override {}
  void set_texcoord(om::HalfedgeHandle, const om::Vec3f&) override {}
  void set_status(om::HalfedgeHandle, const om::Attributes::StatusInfo&) override {}
  void set_color(om::EdgeHandle, const om::Vec3uc&) override {}
  void set_color(om::EdgeHandle, const om::Vec4uc&) override {}
  void set_color(om::EdgeHandle, const om::Vec3f&) override {}
  void set_color(om::EdgeHandle, const om::Vec4f&) override {}
  void set_status(om::EdgeHandle, const om::Attributes::StatusInfo&) override {}
  void set_normal(om::FaceHandle, const om::Vec3f&) override {}
  void set_normal(om::FaceHandle, const om::Vec3d&) override {}
  void set_color(om::FaceHandle, const om::Vec3uc&) override {}
  void set_color(om::FaceHandle, const om::Vec4uc&) override {}
  void set_color(om::FaceHandle, const om::Vec3f&) override {}
  void set_color(om::FaceHandle, const om::Vec4f&) override {}
  void set_status(om::FaceHandle, const om::Attributes::StatusInfo&) override {}
  void add_texture_information(int, std::string) override {}

  void reserve(unsigned int nv, unsigned int, unsigned int nf) override {
    points.reserve(nv);
    corner_start.reserve(static_cast<size_t>(nf) + 1);
    corners.reserve(3 * static_cast<size_t>(nf));
  }
  size_t n_vertices() const override { return points.size(); }
  size_t n_faces() const override { return corner_start.size() - 1; }
  size_t n_edges() const override { return 0; }
};

std::string format_double(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

// The whole file's bytes.
std::string file_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IOError("cannot read mesh '" + path + "': cannot open the file");
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// Binary PLY and STL say their byte order; this machine's may differ.
bool host_little_endian() {
  const uint16_t one = 1;
  unsigned char first = 0;
  std::memcpy(&first, &one, 1);
  return first == 1;
}

// The T stored at `at`, its bytes reversed first when `swap`.
template <typename T>
T load(const char* at, bool swap) {
  unsigned char raw[sizeof(T)];
  std::memcpy(raw, at, sizeof raw);
  if (swap) std::reverse(raw, raw + sizeof raw);
  T value;
  std::memcpy(&value, raw, sizeof value);
  return value;
}

// A whole token as an integer; false if it is not one, or out of Int's range.
template <typename Int>
bool parse_integer(std::string_view token, Int& out) {
  const auto [end, ec] = std::from_chars(token.data(), token.data() + token.size(), out);
  return ec == std::errc() && end == token.data() + token.size();
}

// A text mesh file read record by record: a record is a line's whitespace-separated tokens, its
// '#' comment removed; lines end at LF, CR LF or a lone CR, and blank ones are skipped. With
// continuation (OBJ), a line ending in a backslash goes on on the next one. A UTF-8 byte order
// mark is skipped; UTF-16 text (a byte order mark, or every other byte NUL) is refused by name,
// where a reader would otherwise find no records or garbage in it.
class TextRecords {
 public:
  TextRecords(const std::string& path, const char* format, bool continuation)
      : TextRecords(path, format, continuation, file_bytes(path)) {}
  // The file's bytes already read (STL reads them first to tell binary from text).
  TextRecords(const std::string& path, const char* format, bool continuation, std::string text)
      : path_(path), format_(format), continuation_(continuation), text_(std::move(text)) {
    // UTF-16 without a byte order mark shows as every other byte NUL in ASCII text.
    const auto byte = [&](size_t i) { return i < text_.size() ? text_[i] : 'x'; };
    const bool utf16 = text_.compare(0, 2, "\xFF\xFE") == 0 || text_.compare(0, 2, "\xFE\xFF") == 0 ||
                       (byte(0) != 0 && byte(1) == 0 && byte(2) != 0 && byte(3) == 0) ||
                       (byte(0) == 0 && byte(1) != 0 && byte(2) == 0 && byte(3) != 0);
    if (utf16)
      throw IOError("cannot read mesh '" + path + "': the " + format_ +
                    " file is UTF-16 text; save it as UTF-8 or ASCII");
    at_ = text_.compare(0, 3, "\xEF\xBB\xBF") == 0 ? 3 : 0;
  }

  // The next record's tokens (views into the file's text); false at the end.
  bool next(std::vector<std::string_view>& tokens) {
    tokens.clear();
    while (at_ < text_.size()) {
      const size_t end = std::min(text_.find_first_of("\r\n", at_), text_.size());
      std::string_view line(text_.data() + at_, end - at_);
      at_ = std::min(text_.size(), end + (end < text_.size() && text_[end] == '\r' && end + 1 < text_.size() &&
                                                  text_[end + 1] == '\n' ? 2 : 1));
      ++line_number_;
      line = line.substr(0, line.find('#'));
      const size_t last = line.find_last_not_of(" \t\f\v");
      const bool continued = continuation_ && last != std::string_view::npos && line[last] == '\\';
      if (continued) line = line.substr(0, last);
      size_t at = 0;
      while ((at = line.find_first_not_of(" \t\f\v", at)) != std::string_view::npos) {
        const size_t stop = std::min(line.find_first_of(" \t\f\v", at), line.size());
        tokens.push_back(line.substr(at, stop - at));
        at = stop;
      }
      if (!continued && !tokens.empty()) return true;
    }
    return !tokens.empty();
  }
  // The line the last record ended on.
  int line_number() const { return line_number_; }
  // The file's bytes, and where the next record starts (a binary body after a text header).
  const std::string& text() const { return text_; }
  size_t offset() const { return at_; }
  // An error at that line, or at an earlier one.
  IOError fail(const std::string& what, int line = -1) const {
    return IOError("cannot read mesh '" + path_ + "': " + format_ + " line " +
                   std::to_string(line < 0 ? line_number_ : line) + ": " + what);
  }
  // A token as an error shows it: control characters (OpenSCAD's unparseable.stl hides one
  // among spaces) as \xNN.
  static std::string shown(std::string_view token) {
    std::string out;
    for (const char c : token) {
      const auto u = static_cast<unsigned char>(c);
      if (u >= 32 && u != 127) {
        out += c;
      } else {
        static const char hex[] = "0123456789ABCDEF";
        out += "\\x";
        out += hex[u >> 4];
        out += hex[u & 15];
      }
    }
    return out;
  }
  // A decimal number (a leading '+' allowed, as C's strtod does) of `what` `index` (named in
  // the error: "vertex 7").
  double number(std::string_view token, const char* what, long long index) const {
    const std::string_view digits = token.size() > 1 && token[0] == '+' ? token.substr(1) : token;
    double v = 0;
    const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), v);
    if (ec == std::errc::result_out_of_range)
      throw fail("a number out of range for " + std::string(what) + " " + std::to_string(index) + ": '" +
                 shown(token) + "'");
    if (ec != std::errc() || end != digits.data() + digits.size())
      throw fail("expected a number for " + std::string(what) + " " + std::to_string(index) + ", got '" +
                 shown(token) + "'");
    return v;
  }

 private:
  std::string path_;
  const char* format_;
  bool continuation_;
  std::string text_;
  size_t at_ = 0;
  int line_number_ = 0;
};

// An ASCII OFF file (Geomview's format as CGAL, MeshLab and others write it): '#' comments
// anywhere, an optional [ST][C][N][4][n]OFF keyword (the counts may follow on its line), then
// one vertex and one face per line, each line's extra numbers (normals, colors, texture
// coordinates) ignored. OpenMesh's reader stops at a comment before the keyword and reads
// comment lines between the records as numbers, which turned valid files into NaN coordinates
// or out-of-range indices. Binary OFF is left to OpenMesh (returns false). Throws IOError naming
// the line of a malformed record.
bool read_off_text(const std::string& path, SoupImporter& soup) {
  TextRecords file(path, "OFF", false);
  auto fail = [&](const std::string& what) { return file.fail(what); };
  auto next_record = [&](std::vector<std::string_view>& tokens) { return file.next(tokens); };
  // what, and the face it belongs to if face >= 0, name the number in the error.
  auto count = [&](std::string_view token, const char* what, int face = -1) {
    int v = 0;
    if (!parse_integer(token, v) || v < 0) {
      // A string of digits that does not fit is too large, not malformed.
      const bool digits = !token.empty() && token.find_first_not_of("0123456789") == std::string_view::npos;
      throw fail((digits ? "a number too large (above " + std::to_string(INT_MAX) + ") for "
                         : "expected a non-negative integer for ") +
                 std::string(what) + (face >= 0 ? " of face " + std::to_string(face) : std::string()) + ", got '" +
                 std::string(token) + "'");
    }
    return v;
  };

  std::vector<std::string_view> tokens;
  if (!next_record(tokens)) throw IOError("cannot read mesh '" + path + "': the OFF file is empty");
  size_t first = 0;
  bool homogeneous = false;
  int dimension = 3;
  std::string keyword(tokens[0]);
  for (char& c : keyword) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  if (keyword.size() >= 3 && keyword.compare(keyword.size() - 3, 3, "OFF") == 0) {
    std::string prefix(tokens[0].substr(0, keyword.size() - 3));  // as written: 'n' is not 'N'
    if (prefix.find_first_not_of("STCN4nstc") != std::string::npos) throw fail("unknown OFF keyword '" + std::string(tokens[0]) + "'");
    for (char& c : prefix)
      if (c != 'n') c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    homogeneous = prefix.find('4') != std::string::npos;
    if (tokens.size() > 1 && (tokens[1] == "BINARY" || tokens[1] == "binary")) return false;
    first = 1;
    if (prefix.find('n') != std::string::npos) {  // the dimension comes first
      if (first == tokens.size()) {
        if (!next_record(tokens)) throw fail("missing the dimension of an nOFF file");
        first = 0;
      }
      dimension = count(tokens[first++], "the dimension");
      if (dimension < 2) throw fail("an nOFF dimension below 2");
    }
  }
  if (first == tokens.size()) {
    if (!next_record(tokens)) throw fail("missing the vertex and face counts");
    first = 0;
  }
  if (tokens.size() - first < 2) throw fail("expected the vertex and face counts");
  const int nv = count(tokens[first], "the vertex count");
  const int nf = count(tokens[first + 1], "the face count");
  const size_t coordinates = static_cast<size_t>(dimension) + (homogeneous ? 1 : 0);
  // Counts are the file's claim; a bound keeps a corrupt header from asking for gigabytes up front.
  soup.reserve(static_cast<unsigned>(std::min(nv, 1 << 20)), 0, static_cast<unsigned>(std::min(nf, 1 << 20)));
  for (int v = 0; v < nv; ++v) {
    if (!next_record(tokens))
      throw fail("the file ends at vertex " + std::to_string(v) + " of " + std::to_string(nv));
    if (tokens.size() < coordinates)
      throw fail("vertex " + std::to_string(v) + " has " + std::to_string(tokens.size()) + " numbers, expected " +
                 std::to_string(coordinates) + " (one vertex per line)");
    double p[3] = {0, 0, 0};
    for (int k = 0; k < std::min(dimension, 3); ++k) p[k] = file.number(tokens[static_cast<size_t>(k)], "vertex", v);
    if (homogeneous) {
      const double w = file.number(tokens[static_cast<size_t>(dimension)], "vertex", v);
      for (double& x : p) x /= w;  // w == 0 gives inf, which validation reports with the vertex
    }
    soup.add_vertex(om::Vec3d(p[0], p[1], p[2]));
  }
  SoupImporter::VHandles corners;
  for (int f = 0; f < nf; ++f) {
    if (!next_record(tokens)) throw fail("the file ends at face " + std::to_string(f) + " of " + std::to_string(nf));
    const int n = count(tokens[0], "the corner count", f);
    if (n < 3) throw fail("face " + std::to_string(f) + " has " + std::to_string(n) + " corners (at least 3 expected)");
    if (tokens.size() < static_cast<size_t>(n) + 1)
      throw fail("face " + std::to_string(f) + " lists " + std::to_string(tokens.size() - 1) + " of its " +
                 std::to_string(n) + " corners");
    corners.clear();
    for (int k = 1; k <= n; ++k)
      corners.emplace_back(count(tokens[static_cast<size_t>(k)], "a corner", f));
    soup.add_face(corners);
  }
  return true;
}

// An OBJ file's polygons (Wavefront's format as Blender, Maya and most tools write it): 'v'
// vertices (x y z; a weight or a color after them ignored) and 'f' faces of 3 or more corners,
// each 'v', 'v/vt', 'v/vt/vn' or 'v//vn' with a vertex index from 1, or from -1 back for the
// vertices read so far; every other statement (texture coordinates, normals, groups, materials,
// lines, curves) is ignored, and a line ending in a backslash goes on on the next. OpenMesh's
// reader dropped the corners of a face that repeat a vertex (the bridge of a polygon with a
// hole, whose triangles were then left out), skipped faces of fewer than 3 corners, and named
// no line for a bad index. Throws IOError naming the line of a malformed record.
void read_obj_text(const std::string& path, SoupImporter& soup) {
  TextRecords file(path, "OBJ", true);
  std::vector<std::string_view> tokens;
  SoupImporter::VHandles corners;
  // Positive indices may point past the vertices read so far (a few writers put the faces
  // first), so they are checked at the end: the largest, its corner and its line.
  int largest = -1, largest_corner = 0, largest_line = 0;
  while (file.next(tokens)) {
    if (tokens[0] == "v") {
      const int v = static_cast<int>(soup.points.size());
      if (tokens.size() < 4)
        throw file.fail("vertex " + std::to_string(v + 1) + " has " + std::to_string(tokens.size() - 1) +
                        " coordinates, expected x y z");
      double p[3];
      for (size_t k = 0; k < 3; ++k) p[k] = file.number(tokens[k + 1], "vertex", v + 1);
      soup.add_vertex(om::Vec3d(p[0], p[1], p[2]));
    } else if (tokens[0] == "f" || tokens[0] == "fo") {  // "fo": the format's old name for a face
      if (tokens.size() < 4)
        throw file.fail("a face of " + std::to_string(tokens.size() - 1) + " corners (at least 3 expected)");
      const int read_so_far = static_cast<int>(soup.points.size());
      corners.clear();
      for (size_t k = 1; k < tokens.size(); ++k) {
        std::string_view field = tokens[k].substr(0, tokens[k].find('/'));
        if (field.size() > 1 && field[0] == '+') field.remove_prefix(1);  // as C's strtol takes it
        int index = 0;
        if (!parse_integer(field, index))
          throw file.fail("expected a vertex index for corner " + std::to_string(k) + ", got '" + std::string(tokens[k]) + "'");
        if (index == 0)
          throw file.fail("corner " + std::to_string(k) + " refers to vertex 0 (OBJ vertex indices start at 1)");
        if (index < 0 && read_so_far + index < 0)
          throw file.fail("corner " + std::to_string(k) + " refers to vertex " + std::to_string(index) + ", but only " +
                          std::to_string(read_so_far) + " vertices come before it");
        const int vertex = index > 0 ? index - 1 : read_so_far + index;
        if (vertex > largest) {
          largest = vertex;
          largest_corner = static_cast<int>(k);
          largest_line = file.line_number();
        }
        corners.emplace_back(vertex);
      }
      soup.add_face(corners);
    }
  }
  if (largest >= static_cast<int>(soup.points.size()))
    throw file.fail("corner " + std::to_string(largest_corner) + " refers to vertex " + std::to_string(largest + 1) +
                        ", but the file has " + std::to_string(soup.points.size()) + " vertices",
                    largest_line);
}

// A PLY file (Turk's format as scanners, MeshLab and Blender write it), ASCII or binary of
// either byte order: the vertex element's x, y and z (any scalar type), the face element's
// vertex_indices (or vertex_index) list, every other element and property read past. OpenMesh's
// reader took a list property it did not expect for numbers and read the rest of the file out
// of step (assimp's issue623.ply: 21 vertices of positions and normals mixed, no face), and
// said only "malformed" of an empty or a truncated file. Throws IOError naming the header line,
// the ASCII line, or the element a binary file ends in.
void read_ply(const std::string& path, SoupImporter& soup) {
  TextRecords file(path, "PLY", false);
  std::vector<std::string_view> tokens;
  if (!file.next(tokens)) throw IOError("cannot read mesh '" + path + "': the PLY file is empty");
  // COMPAS writes the magic word in capitals, with CRLF lines (its samples' tubemesh.ply).
  if (tokens[0] != "ply" && tokens[0] != "PLY") throw file.fail("not a PLY file (it does not start with 'ply')");
  enum class Type { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64 };
  auto type_of = [&](std::string_view name) {
    static const std::pair<const char*, Type> names[] = {
        {"char", Type::Int8},     {"int8", Type::Int8},     {"uchar", Type::UInt8},    {"uint8", Type::UInt8},
        {"short", Type::Int16},   {"int16", Type::Int16},   {"ushort", Type::UInt16},  {"uint16", Type::UInt16},
        {"int", Type::Int32},     {"int32", Type::Int32},   {"uint", Type::UInt32},    {"uint32", Type::UInt32},
        {"float", Type::Float32}, {"float32", Type::Float32}, {"double", Type::Float64}, {"float64", Type::Float64}};
    for (const auto& [n, t] : names)
      if (name == n) return t;
    throw file.fail("unknown property type '" + std::string(name) + "'");
  };
  struct Property {
    std::string name;
    Type type = Type::Float32;
    bool list = false;
    Type count_type = Type::UInt8;
  };
  struct Element {
    std::string name;
    long long count = 0;
    std::vector<Property> properties;
    int xyz[3] = {-1, -1, -1};  // a vertex element's x, y, z properties
    int indices = -1;           // a face element's vertex_indices (or vertex_index) list
  };
  std::vector<Element> elements;
  enum class Format { Ascii, Little, Big } format = Format::Ascii;
  bool has_format = false;
  for (;;) {
    if (!file.next(tokens)) throw file.fail("the header has no end_header line");
    const std::string_view key = tokens[0];
    if (key == "end_header") break;
    if (key == "comment" || key == "obj_info") continue;
    if (key == "format") {
      if (tokens.size() < 2) throw file.fail("a format line without a format");
      if (tokens[1] == "ascii") format = Format::Ascii;
      else if (tokens[1] == "binary_little_endian") format = Format::Little;
      else if (tokens[1] == "binary_big_endian") format = Format::Big;
      else throw file.fail("unknown format '" + std::string(tokens[1]) + "'");
      has_format = true;
    } else if (key == "element") {
      long long n = -1;
      if (tokens.size() < 3 || !parse_integer(tokens[2], n) || n < 0) throw file.fail("expected 'element NAME COUNT'");
      elements.push_back({std::string(tokens[1]), n, {}});
    } else if (key == "property") {
      if (elements.empty()) throw file.fail("a property before any element");
      Property property;
      if (tokens.size() >= 5 && tokens[1] == "list") {
        property.list = true;
        property.count_type = type_of(tokens[2]);
        property.type = type_of(tokens[3]);
        property.name = std::string(tokens[4]);
      } else if (tokens.size() >= 3 && tokens[1] != "list") {
        property.type = type_of(tokens[1]);
        property.name = std::string(tokens[2]);
      } else {
        throw file.fail("expected 'property TYPE NAME' or 'property list COUNT_TYPE TYPE NAME'");
      }
      elements.back().properties.push_back(std::move(property));
    }
    // Anything else is passed over, as other readers do: Blender 2.4x wrote its "Created by"
    // note without the comment keyword.
  }
  if (!has_format) throw file.fail("the header has no format line");
  // The header's elements, checked here so that an error names the end_header line.
  static constexpr size_t size_of[] = {1, 1, 2, 2, 4, 4, 4, 8};
  bool has_vertices = false;
  for (Element& element : elements) {
    for (int k = 0; k < static_cast<int>(element.properties.size()); ++k) {
      const Property& q = element.properties[static_cast<size_t>(k)];
      if (element.name == "vertex" && !q.list && q.name.size() == 1 && q.name[0] >= 'x' && q.name[0] <= 'z')
        element.xyz[q.name[0] - 'x'] = k;
      if (element.name == "face" && q.list && (q.name == "vertex_indices" || q.name == "vertex_index")) element.indices = k;
    }
    if (element.name == "vertex") {
      if (element.xyz[0] < 0 || element.xyz[1] < 0 || element.xyz[2] < 0)
        throw file.fail("the vertex element has no x, y and z properties");
      has_vertices = true;
    }
    if (element.name == "face" && element.indices < 0) throw file.fail("the face element has no vertex_indices list");
  }
  if (!has_vertices) throw file.fail("the header declares no vertex element");
  // Binary data starts right after end_header's line ending, which is the first line's: a file
  // whose lines end in a lone CR may start its data with a byte 10, which is no LF of the header.
  size_t body = file.offset();
  if (format != Format::Ascii) {
    const std::string& text = file.text();
    const size_t first_end = text.find_first_of("\r\n");
    const bool lone_cr = first_end != std::string::npos && text[first_end] == '\r' && text.compare(first_end, 2, "\r\n") != 0;
    // The records took a CR and an LF after it for one line ending; in a file of lone CRs that
    // LF is data.
    if (lone_cr && body >= 2 && text[body - 1] == '\n' && text[body - 2] == '\r') --body;
    // A count the bytes left cannot hold is refused at once (a corrupt header may declare 2^40
    // vertices of a tiny file); an element of no properties holds no data at all.
    size_t left = text.size() - std::min(body, text.size());
    for (const Element& element : elements) {
      size_t least = 0;  // bytes per instance at the least: a list may be empty
      for (const Property& q : element.properties) least += size_of[static_cast<int>(q.list ? q.count_type : q.type)];
      if (least > 0 && static_cast<unsigned long long>(element.count) > left / least)
        throw IOError("cannot read mesh '" + path + "': PLY binary data: the header's element '" + element.name +
                      "' has " + std::to_string(element.count) + ", more than the " + std::to_string(left) +
                      " bytes after it can hold (the file is cut short)");
      left -= static_cast<size_t>(element.count) * least;
    }
  }

  // Values are read one at a time, as text or as bytes, into doubles (every PLY type fits).
  const std::string& bytes = file.text();
  size_t at = body;
  std::vector<std::string_view> line;
  size_t next_token = 0;
  const char* element_name = "";
  long long instance = 0, instances = 0;
  // An error in the body: at its line in ASCII, in the element and instance in binary.
  auto fail = [&](const std::string& what) {
    if (format == Format::Ascii) return file.fail(what);
    return IOError("cannot read mesh '" + path + "': PLY binary data: " + what);
  };
  auto where = [&]() { return std::string(element_name) + " " + std::to_string(instance); };
  auto ends = [&]() {
    return fail("the file ends in " + where() + " of " + std::to_string(instances) +
                (format == Format::Ascii ? "" : " (it is cut short)"));
  };
  const bool swap = (format == Format::Big) == host_little_endian();  // the file's order is not ours
  auto read = [&](Type type, const std::string& what) -> double {
    if (format == Format::Ascii) {
      if (next_token >= line.size())
        throw fail(where() + " has " + std::to_string(line.size()) +
                   " numbers, fewer than the header's properties take (one " + element_name + " per line)");
      return file.number(line[next_token++], what.c_str(), instance);
    }
    const size_t n = size_of[static_cast<int>(type)];
    if (at > bytes.size() || bytes.size() - at < n) throw ends();
    const char* value = bytes.data() + at;
    at += n;
    switch (type) {
      case Type::Int8: return load<int8_t>(value, swap);
      case Type::UInt8: return load<uint8_t>(value, swap);
      case Type::Int16: return load<int16_t>(value, swap);
      case Type::UInt16: return load<uint16_t>(value, swap);
      case Type::Int32: return load<int32_t>(value, swap);
      case Type::UInt32: return load<uint32_t>(value, swap);
      case Type::Float32: return load<float>(value, swap);
      case Type::Float64: return load<double>(value, swap);
    }
    return 0;
  };
  auto whole = [&](double v, const std::string& what) {
    if (v == std::floor(v) && (v < std::numeric_limits<int>::min() || v > std::numeric_limits<int>::max()))
      throw fail(what + " " + std::to_string(instance) + " is out of range: " + std::to_string(static_cast<long long>(v)));
    if (!(v == std::floor(v)))
      throw fail("expected an integer for " + what + " " + std::to_string(instance) + ", got " + format_double(v));
    return static_cast<int>(v);
  };
  SoupImporter::VHandles corners;
  for (const Element& element : elements) {
    if (element.properties.empty()) continue;  // no data
    element_name = element.name.c_str();
    instances = element.count;
    const bool is_vertex = element.name == "vertex", is_face = element.name == "face";
    const int* xyz = element.xyz;
    const int indices = element.indices;
    if (is_vertex) soup.reserve(static_cast<unsigned>(std::min(element.count, 1LL << 20)), 0, 0);
    // What an error names: "y of vertex" 7, "vertex_indices of face" 3.
    std::vector<std::string> label, count_label;
    for (const Property& property : element.properties) {
      label.push_back(property.name + " of " + element.name);
      count_label.push_back("the count of " + property.name + " of " + element.name);
    }
    for (instance = 0; instance < element.count; ++instance) {
      double p[3] = {0, 0, 0};
      corners.clear();
      if (format == Format::Ascii) {
        if (!file.next(line)) throw ends();
        next_token = 0;
      }
      for (int k = 0; k < static_cast<int>(element.properties.size()); ++k) {
        const Property& property = element.properties[static_cast<size_t>(k)];
        if (!property.list) {
          const double v = read(property.type, label[static_cast<size_t>(k)]);
          for (int c = 0; c < 3; ++c)
            if (k == xyz[c]) p[c] = v;
          continue;
        }
        const std::string& counted = count_label[static_cast<size_t>(k)];
        const int n = whole(read(property.count_type, counted), counted);
        if (n < 0) throw fail("a negative count in " + where());
        for (int i = 0; i < n; ++i) {
          const double v = read(property.type, label[static_cast<size_t>(k)]);
          if (k == indices) corners.emplace_back(whole(v, label[static_cast<size_t>(k)]));
        }
      }
      if (format == Format::Ascii && next_token < line.size())
        throw fail(where() + " has " + std::to_string(line.size()) + " numbers, more than the header's properties take (" +
                   std::to_string(next_token) + ", one " + element_name + " per line)");
      if (is_vertex) soup.add_vertex(om::Vec3d(p[0], p[1], p[2]));
      if (is_face) soup.add_face(corners);
    }
  }
}

// An STL file, binary or ASCII: every facet a triangle, its corners welded where their
// coordinates are equal (STL shares no vertices), numbered in the order first met. Binary when
// the size is the 84 + 50 n bytes its count n says (binary headers may begin "solid" too), else
// ASCII "solid ... facet normal ... outer loop, vertex x y z three times, endloop, endfacet ...
// endsolid", the words after endloop, endfacet and endsolid ignored. OpenMesh's ASCII reader
// took a word for a coordinate and a facet of four vertices in its stride, which came out as
// "repeated face" (OpenSCAD's invalidvertex.stl and toomanyvertices.stl). Throws IOError naming
// the line, or the facet where binary data ends.
void read_stl(const std::string& path, SoupImporter& soup) {
  std::string bytes = file_bytes(path);
  if (bytes.empty()) throw IOError("cannot read mesh '" + path + "': the STL file is empty");
  struct Key {
    double x, y, z;
    bool operator==(const Key& o) const { return x == o.x && y == o.y && z == o.z; }
  };
  struct KeyHash {
    size_t operator()(const Key& k) const {
      // -0 and +0 are one vertex, as they compare equal.
      auto bits = [](double v) {
        uint64_t b;
        v = v == 0 ? 0.0 : v;
        std::memcpy(&b, &v, sizeof b);
        return b;
      };
      uint64_t h = bits(k.x) * 0x9E3779B97F4A7C15ull;
      h ^= bits(k.y) + 0x632BE59BD9B4E019ull + (h << 6) + (h >> 2);
      h ^= bits(k.z) + 0x94D049BB133111EBull + (h << 6) + (h >> 2);
      return static_cast<size_t>(h ^ (h >> 31));
    }
  };
  std::unordered_map<Key, int, KeyHash> index_of;
  auto weld = [&](double x, double y, double z) {
    const auto [it, inserted] = index_of.emplace(Key{x, y, z}, static_cast<int>(soup.points.size()));
    if (inserted) soup.add_vertex(om::Vec3d(x, y, z));
    return om::VertexHandle(it->second);
  };
  SoupImporter::VHandles corners(3);
  const bool swap = !host_little_endian();  // STL is little-endian
  const uint32_t count = bytes.size() >= 84 ? load<uint32_t>(bytes.data() + 80, swap) : 0;
  const bool binary = bytes.size() >= 84 && bytes.size() == 84 + 50ull * count;
  if (binary) {
    index_of.reserve(static_cast<size_t>(count) / 2 + 1);
    soup.reserve(count / 2, 0, count);
    for (uint32_t f = 0; f < count; ++f) {
      const char* facet = bytes.data() + 84 + 50ull * f + 12;  // after its normal
      for (int c = 0; c < 3; ++c) {
        const char* corner = facet + 12 * c;
        corners[static_cast<size_t>(c)] =
            weld(load<float>(corner, swap), load<float>(corner + 4, swap), load<float>(corner + 8, swap));
      }
      soup.add_face(corners);
    }
    return;
  }
  // Binary data of a size its count does not match may still begin "solid": NUL bytes say so.
  const bool text = std::string_view(bytes.data(), std::min<size_t>(bytes.size(), 512)).find('\0') == std::string_view::npos;
  const size_t first_word = bytes.find_first_not_of(" \t\r\n", bytes.compare(0, 3, "\xEF\xBB\xBF") == 0 ? 3 : 0);
  const bool solid = first_word != std::string::npos && bytes.compare(first_word, 5, "solid") == 0;
  if (!text || !solid) {
    if (bytes.size() >= 84)
      throw IOError("cannot read mesh '" + path + "': a binary STL of " + std::to_string(count) + " facets needs " +
                    std::to_string(84 + 50ull * count) + " bytes, the file has " + std::to_string(bytes.size()) +
                    " (cut short, or not an STL file)");
    throw IOError("cannot read mesh '" + path + "': not an STL file (ASCII STL starts with 'solid', binary has 84 "
                  "bytes or more)");
  }
  TextRecords file(path, "STL", false, std::move(bytes));
  std::vector<std::string_view> tokens;
  file.next(tokens);  // "solid" and its name
  auto expect = [&](const char* word, const char* where) {
    if (!file.next(tokens)) throw file.fail(std::string("the file ends ") + where + " (no endsolid)");
    if (tokens[0] != word)
      throw file.fail("expected '" + std::string(word) + "' " + where + ", got '" + std::string(tokens[0]) + "'");
  };
  int facet = 0;
  for (;;) {
    if (!file.next(tokens)) throw file.fail("the file ends after facet " + std::to_string(facet) + " (no endsolid)");
    if (tokens[0] == "endsolid") {
      // Another solid may follow (one file, several parts).
      if (!file.next(tokens)) break;
      if (tokens[0] != "solid") throw file.fail("expected 'solid' or the end after 'endsolid', got '" + std::string(tokens[0]) + "'");
      continue;
    }
    if (tokens[0] != "facet") throw file.fail("expected 'facet' or 'endsolid', got '" + std::string(tokens[0]) + "'");
    const std::string in_facet = "in facet " + std::to_string(facet);
    expect("outer", in_facet.c_str());
    for (int c = 0; c < 3; ++c) {
      if (!file.next(tokens)) throw file.fail("the file ends " + in_facet);
      if (tokens[0] == "endloop")
        throw file.fail("facet " + std::to_string(facet) + " has " + std::to_string(c) + " vertices (3 expected)");
      if (tokens[0] != "vertex") throw file.fail("expected 'vertex' " + in_facet + ", got '" + std::string(tokens[0]) + "'");
      if (tokens.size() < 4) throw file.fail("a vertex of facet " + std::to_string(facet) + " with fewer than 3 coordinates");
      const double x = file.number(tokens[1], "a vertex of facet", facet), y = file.number(tokens[2], "a vertex of facet", facet),
                   z = file.number(tokens[3], "a vertex of facet", facet);
      corners[static_cast<size_t>(c)] = weld(x, y, z);
    }
    if (!file.next(tokens)) throw file.fail("the file ends " + in_facet);
    if (tokens[0] == "vertex") {
      int extra = 1;
      while (file.next(tokens) && tokens[0] == "vertex") ++extra;
      throw file.fail("facet " + std::to_string(facet) + " has " + std::to_string(3 + extra) + " vertices (3 expected)");
    }
    if (tokens[0] != "endloop") throw file.fail("expected 'endloop' " + in_facet + ", got '" + std::string(tokens[0]) + "'");
    expect("endfacet", in_facet.c_str());
    soup.add_face(corners);
    ++facet;
  }
}

// OpenMesh's readers print what they skip on its own streams: standard PLY header lines such
// as obj_info, missing OBJ material files. For a mesh that loads that is noise on the user's
// terminal; a file that does not load is reported from the reader's return value instead.
class QuietReaders {
 public:
  QuietReaders() : err_(omerr().is_enabled()), log_(omlog().is_enabled()), out_(omout().is_enabled()) {
    omerr().disable();
    omlog().disable();
    omout().disable();
  }
  ~QuietReaders() {
    if (err_) omerr().enable();
    if (log_) omlog().enable();
    if (out_) omout().enable();
  }
  QuietReaders(const QuietReaders&) = delete;
  QuietReaders& operator=(const QuietReaders&) = delete;

 private:
  bool err_, log_, out_;
};

}  // namespace

TriMesh read_mesh(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw IOError("cannot read mesh '" + path + "': no such file");
  // Touch the reader singletons so they are registered even in a static OpenMesh build.
  (void)om::IO::OFFReader();
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext != ".obj" && ext != ".off" && ext != ".ply" && ext != ".stl")
    throw IOError("cannot read mesh '" + path + "': unsupported format (use OBJ, OFF, PLY or STL)");
  SoupImporter soup;
  if (ext == ".obj") {
    read_obj_text(path, soup);
  } else if (ext == ".ply") {
    read_ply(path, soup);
  } else if (ext == ".stl") {
    read_stl(path, soup);
  } else if (ext != ".off" || !read_off_text(path, soup)) {
    om::IO::Options options;
    const QuietReaders quiet;
    bool read = false;
    try {
      read = om::IO::IOManager().read(path, soup, options);
    } catch (const std::exception&) {  // a malformed binary file can make a reader over-allocate
      read = false;
    }
    if (!read) throw IOError("cannot read mesh '" + path + "': the file is malformed or unreadable");
  }

  TriMesh mesh;
  const int nv = static_cast<int>(soup.points.size());
  mesh.positions.resize(nv, 3);
  for (int v = 0; v < nv; ++v)
    for (int k = 0; k < 3; ++k) mesh.positions(v, k) = soup.points[v][k];
  std::vector<std::array<int, 3>> tris;
  std::vector<int> ids;
  tris.reserve(soup.corners.size());
  ids.reserve(soup.corners.size());
  std::vector<int> poly;
  const int np = static_cast<int>(soup.corner_start.size()) - 1;
  for (int p = 0; p < np; ++p) {
    poly.assign(soup.corners.begin() + soup.corner_start[p], soup.corners.begin() + soup.corner_start[p + 1]);
    const size_t before = tris.size();
    triangulate_polygon(poly, mesh.positions, tris);
    ids.insert(ids.end(), tris.size() - before, p);
  }
  mesh.triangles.resize(static_cast<Eigen::Index>(tris.size()), 3);
  mesh.polygon_ids.resize(static_cast<Eigen::Index>(tris.size()));
  for (size_t f = 0; f < tris.size(); ++f) {
    for (int k = 0; k < 3; ++k) mesh.triangles(static_cast<Eigen::Index>(f), k) = tris[f][k];
    mesh.polygon_ids[static_cast<Eigen::Index>(f)] = ids[f];
  }
  return mesh;
}

void write_file_atomic(const std::string& path, const std::string& contents) {
  namespace fs = std::filesystem;
  static std::atomic<unsigned> counter{0};
  const auto stamp = std::chrono::steady_clock::now().time_since_epoch().count();
  const fs::path target(path);
  fs::path temp = target;
  temp += ".tmp" + std::to_string(stamp) + "_" + std::to_string(counter++);
  {
    std::ofstream out(temp, std::ios::binary | std::ios::trunc);
    if (!out) throw IOError("cannot write '" + path + "': cannot create a temporary file beside it");
    out.write(contents.data(), static_cast<std::streamsize>(contents.size()));
    out.flush();
    if (!out) {
      out.close();
      std::error_code ignored;
      fs::remove(temp, ignored);
      throw IOError("cannot write '" + path + "': write failed (disk full?)");
    }
  }
  std::error_code ec;
  fs::rename(temp, target, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(temp, ignored);
    throw IOError("cannot write '" + path + "': " + ec.message());
  }
}

void write_colored_ply(const std::string& path, const TriMesh& mesh,
                       const std::vector<std::array<unsigned char, 3>>& face_colors) {
  if (static_cast<int>(face_colors.size()) != mesh.num_faces())
    throw InvalidInputError("write_colored_ply: " + std::to_string(face_colors.size()) +
                            " face colors for " + std::to_string(mesh.num_faces()) + " faces");
  std::string s;
  s.reserve(static_cast<size_t>(mesh.num_vertices()) * 60 + static_cast<size_t>(mesh.num_faces()) * 40);
  s += "ply\nformat ascii 1.0\ncomment written by paragraph\n";
  s += "element vertex " + std::to_string(mesh.num_vertices()) + "\n";
  s += "property double x\nproperty double y\nproperty double z\n";
  s += "element face " + std::to_string(mesh.num_faces()) + "\n";
  s += "property list uchar int vertex_indices\n";
  s += "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n";
  for (int v = 0; v < mesh.num_vertices(); ++v) {
    s += format_double(mesh.positions(v, 0)) + ' ' + format_double(mesh.positions(v, 1)) + ' ' +
         format_double(mesh.positions(v, 2)) + '\n';
  }
  for (int f = 0; f < mesh.num_faces(); ++f) {
    s += "3 " + std::to_string(mesh.triangles(f, 0)) + ' ' + std::to_string(mesh.triangles(f, 1)) + ' ' +
         std::to_string(mesh.triangles(f, 2)) + ' ' + std::to_string(face_colors[f][0]) + ' ' +
         std::to_string(face_colors[f][1]) + ' ' + std::to_string(face_colors[f][2]) + '\n';
  }
  write_file_atomic(path, s);
}

void write_obj(const std::string& path, const TriMesh& mesh) {
  std::string s;
  s.reserve(static_cast<size_t>(mesh.num_vertices()) * 60 + static_cast<size_t>(mesh.num_faces()) * 24);
  for (int v = 0; v < mesh.num_vertices(); ++v) {
    s += "v " + format_double(mesh.positions(v, 0)) + ' ' + format_double(mesh.positions(v, 1)) + ' ' +
         format_double(mesh.positions(v, 2)) + '\n';
  }
  for (int f = 0; f < mesh.num_faces(); ++f) {
    s += "f " + std::to_string(mesh.triangles(f, 0) + 1) + ' ' + std::to_string(mesh.triangles(f, 1) + 1) +
         ' ' + std::to_string(mesh.triangles(f, 2) + 1) + '\n';
  }
  write_file_atomic(path, s);
}

}  // namespace paragraph
