#include "paragraph/report/render.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include <Eigen/Geometry>

#include "paragraph/errors.h"
#include "paragraph/mesh/io.h"

namespace paragraph::report {
namespace {

constexpr double kPi = 3.14159265358979323846;

struct Camera {
  Eigen::Vector3d right, up, toward;  // screen x, screen y, from the scene to the camera
};

Camera make_camera(const Eigen::Vector3d& up_axis, const RenderView& view) {
  const Eigen::Vector3d u = up_axis.normalized();
  // A horizontal reference direction: the coordinate axis least aligned with up.
  Eigen::Index least = 0;
  u.cwiseAbs().minCoeff(&least);
  Eigen::Vector3d e = Eigen::Vector3d::Zero();
  e[least] = 1.0;
  const Eigen::Vector3d right0 = (e - e.dot(u) * u).normalized();
  const Eigen::Vector3d front0 = right0.cross(u);  // y-up: +z; z-up: -y (Blender's front view)
  const double az = view.azimuth_deg * kPi / 180.0, el = view.elevation_deg * kPi / 180.0;
  Camera cam;
  cam.toward = (std::cos(el) * (std::cos(az) * front0 + std::sin(az) * right0) + std::sin(el) * u)
                   .normalized();
  cam.right = u.cross(cam.toward).normalized();
  cam.up = cam.toward.cross(cam.right);
  return cam;
}

struct Buffers {
  int w = 0, h = 0;
  std::vector<float> depth;      // larger is nearer; -inf: background
  std::vector<int> face;         // -1: background
  std::vector<unsigned char> on_edge;
};

// Rasterizes every face into one panel [x0, x0 + pw) of the sample buffers.
void rasterize_panel(const TriMesh& mesh, const Camera& cam, const Eigen::Vector3d& center,
                     double scale, int x0, int pw, bool edges, double edge_half_width, Buffers& b) {
  const int nv = mesh.num_vertices();
  std::vector<Eigen::Vector3d> screen(static_cast<size_t>(nv));
  const double cx = x0 + 0.5 * pw, cy = 0.5 * b.h;
  for (int v = 0; v < nv; ++v) {
    const Eigen::Vector3d p = mesh.positions.row(v).transpose() - center;
    screen[static_cast<size_t>(v)] = {cx + scale * p.dot(cam.right), cy - scale * p.dot(cam.up),
                                      p.dot(cam.toward)};
  }
  const int x_end = x0 + pw;
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const Eigen::Vector3d& a = screen[static_cast<size_t>(mesh.triangles(f, 0))];
    const Eigen::Vector3d& q = screen[static_cast<size_t>(mesh.triangles(f, 1))];
    const Eigen::Vector3d& c = screen[static_cast<size_t>(mesh.triangles(f, 2))];
    const double area = (q.x() - a.x()) * (c.y() - a.y()) - (q.y() - a.y()) * (c.x() - a.x());
    if (!std::isfinite(area) || std::fabs(area) < 1e-12) continue;
    const int xmin = std::max(x0, static_cast<int>(std::floor(std::min({a.x(), q.x(), c.x()}))));
    const int xmax = std::min(x_end - 1, static_cast<int>(std::ceil(std::max({a.x(), q.x(), c.x()}))));
    const int ymin = std::max(0, static_cast<int>(std::floor(std::min({a.y(), q.y(), c.y()}))));
    const int ymax = std::min(b.h - 1, static_cast<int>(std::ceil(std::max({a.y(), q.y(), c.y()}))));
    if (xmin > xmax || ymin > ymax) continue;
    const double inv = 1.0 / area;
    // Edge lengths for pixel distances to the edges (edge i is opposite vertex i).
    const double len0 = std::hypot(c.x() - q.x(), c.y() - q.y());
    const double len1 = std::hypot(a.x() - c.x(), a.y() - c.y());
    const double len2 = std::hypot(q.x() - a.x(), q.y() - a.y());
    for (int y = ymin; y <= ymax; ++y) {
      const double py = y + 0.5;
      for (int x = xmin; x <= xmax; ++x) {
        const double px = x + 0.5;
        const double w0 = ((c.x() - q.x()) * (py - q.y()) - (c.y() - q.y()) * (px - q.x())) * inv;
        const double w1 = ((a.x() - c.x()) * (py - c.y()) - (a.y() - c.y()) * (px - c.x())) * inv;
        const double w2 = 1.0 - w0 - w1;
        if (w0 < 0 || w1 < 0 || w2 < 0) continue;
        const float z = static_cast<float>(w0 * a.z() + w1 * q.z() + w2 * c.z());
        const size_t i = static_cast<size_t>(y) * static_cast<size_t>(b.w) + static_cast<size_t>(x);
        if (z <= b.depth[i]) continue;
        b.depth[i] = z;
        b.face[i] = f;
        if (edges) {
          const double d = std::min({w0 * std::fabs(area) / len0, w1 * std::fabs(area) / len1,
                                     w2 * std::fabs(area) / len2});
          b.on_edge[i] = d < edge_half_width ? 1 : 0;
        }
      }
    }
  }
}

// CRC-32 (PNG, ISO 3309) and Adler-32 (zlib).
uint32_t crc32_update(uint32_t crc, const unsigned char* data, size_t n) {
  static const auto table = [] {
    std::array<uint32_t, 256> t{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  for (size_t i = 0; i < n; ++i) crc = table[(crc ^ data[i]) & 0xFF] ^ (crc >> 8);
  return crc;
}

uint32_t adler32(const std::string& data) {
  uint32_t a = 1, b = 0;
  constexpr uint32_t mod = 65521;
  size_t i = 0;
  while (i < data.size()) {
    // 5552 bytes is the largest run that cannot overflow 32 bits before the modulo.
    const size_t end = std::min(data.size(), i + 5552);
    for (; i < end; ++i) {
      a += static_cast<unsigned char>(data[i]);
      b += a;
    }
    a %= mod;
    b %= mod;
  }
  return (b << 16) | a;
}

void put_u32_be(std::string& out, uint32_t v) {
  out.push_back(static_cast<char>((v >> 24) & 0xFF));
  out.push_back(static_cast<char>((v >> 16) & 0xFF));
  out.push_back(static_cast<char>((v >> 8) & 0xFF));
  out.push_back(static_cast<char>(v & 0xFF));
}

void put_chunk(std::string& out, const char type[4], const std::string& data) {
  put_u32_be(out, static_cast<uint32_t>(data.size()));
  const size_t start = out.size();
  out.append(type, 4);
  out += data;
  const uint32_t crc = crc32_update(0xFFFFFFFFu, reinterpret_cast<const unsigned char*>(out.data() + start),
                                    out.size() - start) ^ 0xFFFFFFFFu;
  put_u32_be(out, crc);
}

}  // namespace

Image render_image(const TriMesh& mesh, const std::vector<std::array<unsigned char, 3>>& face_colors,
                   const RenderOptions& options) {
  if (mesh.num_faces() == 0) throw InvalidInputError("render_image: the mesh has no faces");
  if (static_cast<int>(face_colors.size()) != mesh.num_faces())
    throw InvalidInputError("render_image: " + std::to_string(face_colors.size()) +
                            " face colors for " + std::to_string(mesh.num_faces()) + " faces");
  if (options.width <= 0 || options.height <= 0 || options.views.empty())
    throw InvalidInputError("render_image: the image size and the number of views must be positive");
  for (int f = 0; f < mesh.num_faces(); ++f)
    for (int k = 0; k < 3; ++k)
      if (mesh.triangles(f, k) < 0 || mesh.triangles(f, k) >= mesh.num_vertices())
        throw InvalidInputError("render_image: face " + std::to_string(f) +
                                " has an out-of-range vertex index");

  // Bounds over referenced vertices (unreferenced ones may hold anything).
  std::vector<unsigned char> used(static_cast<size_t>(mesh.num_vertices()), 0);
  for (int f = 0; f < mesh.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) used[static_cast<size_t>(mesh.triangles(f, k))] = 1;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (int v = 0; v < mesh.num_vertices(); ++v) {
    if (!used[static_cast<size_t>(v)]) continue;
    const Eigen::Vector3d p = mesh.positions.row(v).transpose();
    if (!p.allFinite()) throw InvalidInputError("render_image: vertex " + std::to_string(v) + " is not finite");
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const Eigen::Vector3d center = 0.5 * (lo + hi);
  double radius = 0;
  for (int v = 0; v < mesh.num_vertices(); ++v)
    if (used[static_cast<size_t>(v)])
      radius = std::max(radius, (mesh.positions.row(v).transpose() - center).norm());
  if (!(radius > 0)) radius = 1;

  Eigen::Vector3d up;
  if (options.up && options.up->norm() > 0) {
    up = options.up->normalized();
  } else {
    Eigen::Index axis = 0;
    (hi - lo).maxCoeff(&axis);
    up = Eigen::Vector3d::Zero();
    up[axis] = 1;
  }

  const int ss = std::clamp(options.supersampling, 1, 4);
  const int n_views = static_cast<int>(options.views.size());
  Buffers b;
  b.w = options.width * ss;
  b.h = options.height * ss;
  const size_t n = static_cast<size_t>(b.w) * static_cast<size_t>(b.h);
  b.depth.assign(n, -std::numeric_limits<float>::infinity());
  b.face.assign(n, -1);
  b.on_edge.assign(n, 0);

  // Same scale in every panel, so sizes compare; the bounding sphere always fits.
  const int panel_w = b.w / n_views;
  const double scale = 0.92 * std::min(panel_w, b.h) / (2.0 * radius);

  // Mean projected edge length decides whether triangle edges are legible.
  double mean_edge = 0;
  {
    const int step = std::max(1, mesh.num_faces() / 2000);
    int count = 0;
    for (int f = 0; f < mesh.num_faces(); f += step, ++count)
      mean_edge += (mesh.positions.row(mesh.triangles(f, 1)) - mesh.positions.row(mesh.triangles(f, 0))).norm();
    mean_edge = count ? mean_edge / count * scale / ss : 0;
  }
  const bool edges = options.edges_min_pixels > 0 && mean_edge >= options.edges_min_pixels;

  std::vector<Camera> cams;
  for (int i = 0; i < n_views; ++i) {
    cams.push_back(make_camera(up, options.views[static_cast<size_t>(i)]));
    rasterize_panel(mesh, cams.back(), center, scale, i * panel_w, panel_w, edges, 0.5 * ss, b);
  }

  // Shade the samples.
  std::vector<double> normal_dot(static_cast<size_t>(mesh.num_faces()) * n_views);
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const Eigen::Vector3d a = mesh.positions.row(mesh.triangles(f, 0)).transpose();
    const Eigen::Vector3d q = mesh.positions.row(mesh.triangles(f, 1)).transpose();
    const Eigen::Vector3d c = mesh.positions.row(mesh.triangles(f, 2)).transpose();
    Eigen::Vector3d nrm = (q - a).cross(c - a);
    const double len = nrm.norm();
    if (len > 0) nrm /= len;
    for (int i = 0; i < n_views; ++i)
      normal_dot[static_cast<size_t>(f) * n_views + i] = std::fabs(nrm.dot(cams[static_cast<size_t>(i)].toward));
  }
  const double ambient = std::clamp(options.ambient, 0.0, 1.0);
  const int k = std::max(1, ss / 2);  // outline half width in samples (about one output pixel wide)
  const float depth_jump = static_cast<float>(0.06 * radius);
  std::vector<float> samples(n * 3);
  for (int y = 0; y < b.h; ++y) {
    for (int x = 0; x < b.w; ++x) {
      const size_t i = static_cast<size_t>(y) * b.w + x;
      float* out = &samples[i * 3];
      const int f = b.face[i];
      if (f < 0) {
        for (int ch = 0; ch < 3; ++ch) out[ch] = options.background[static_cast<size_t>(ch)];
        continue;
      }
      const int view = std::min(n_views - 1, x / panel_w);
      const double light = ambient + (1 - ambient) * normal_dot[static_cast<size_t>(f) * n_views + view];
      const auto& col = face_colors[static_cast<size_t>(f)];
      double shade = light;
      if (b.on_edge[i]) shade *= 0.6;
      if (options.outlines) {
        bool outline = false;
        const int dx[4] = {k, -k, 0, 0}, dy[4] = {0, 0, k, -k};
        for (int d = 0; d < 4 && !outline; ++d) {
          const int xx = x + dx[d], yy = y + dy[d];
          if (xx < 0 || yy < 0 || xx >= b.w || yy >= b.h) continue;
          if (std::min(n_views - 1, xx / panel_w) != view) continue;
          const size_t j = static_cast<size_t>(yy) * b.w + xx;
          const int g = b.face[j];
          if (g < 0) outline = true;                                          // silhouette
          else if (face_colors[static_cast<size_t>(g)] != col) outline = true;  // region border
          else if (b.depth[j] - b.depth[i] > depth_jump) outline = true;      // fold behind
        }
        if (outline) shade *= 0.25;
      }
      for (int ch = 0; ch < 3; ++ch) out[ch] = static_cast<float>(col[static_cast<size_t>(ch)] * shade);
    }
  }

  Image img;
  img.width = options.width;
  img.height = options.height;
  img.rgb.assign(static_cast<size_t>(img.width) * img.height * 3, 0);
  const float norm = 1.0f / static_cast<float>(ss * ss);
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x)
      for (int ch = 0; ch < 3; ++ch) {
        float sum = 0;
        for (int sy = 0; sy < ss; ++sy)
          for (int sx = 0; sx < ss; ++sx)
            sum += samples[(static_cast<size_t>(y * ss + sy) * b.w + (x * ss + sx)) * 3 + ch];
        img.rgb[(static_cast<size_t>(y) * img.width + x) * 3 + ch] =
            static_cast<unsigned char>(std::clamp(std::lround(sum * norm), 0L, 255L));
      }
  return img;
}

Image blank_image(int width, int height, const std::array<unsigned char, 3>& color) {
  if (width <= 0 || height <= 0) throw InvalidInputError("blank_image: the image size must be positive");
  Image img;
  img.width = width;
  img.height = height;
  img.rgb.resize(static_cast<size_t>(width) * height * 3);
  for (size_t i = 0; i < img.rgb.size(); i += 3)
    for (int ch = 0; ch < 3; ++ch) img.rgb[i + ch] = color[static_cast<size_t>(ch)];
  return img;
}

void fill_triangle(Image& image, const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c,
                   const std::array<unsigned char, 3>& color) {
  const double area = (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
  if (!std::isfinite(area) || area == 0) return;
  const int xmin = std::max(0, static_cast<int>(std::floor(std::min({a.x(), b.x(), c.x()}))));
  const int xmax = std::min(image.width - 1, static_cast<int>(std::ceil(std::max({a.x(), b.x(), c.x()}))));
  const int ymin = std::max(0, static_cast<int>(std::floor(std::min({a.y(), b.y(), c.y()}))));
  const int ymax = std::min(image.height - 1, static_cast<int>(std::ceil(std::max({a.y(), b.y(), c.y()}))));
  const double inv = 1.0 / area;
  for (int y = ymin; y <= ymax; ++y) {
    const double py = y + 0.5;
    for (int x = xmin; x <= xmax; ++x) {
      const double px = x + 0.5;
      const double w0 = ((c.x() - b.x()) * (py - b.y()) - (c.y() - b.y()) * (px - b.x())) * inv;
      const double w1 = ((a.x() - c.x()) * (py - c.y()) - (a.y() - c.y()) * (px - c.x())) * inv;
      const double w2 = 1.0 - w0 - w1;
      if (w0 < 0 || w1 < 0 || w2 < 0) continue;
      unsigned char* out = &image.rgb[(static_cast<size_t>(y) * image.width + x) * 3];
      for (int ch = 0; ch < 3; ++ch) out[ch] = color[static_cast<size_t>(ch)];
    }
  }
}

void draw_segment(Image& image, const Eigen::Vector2d& a, const Eigen::Vector2d& b, double width,
                  const std::array<unsigned char, 3>& color, double opacity) {
  if (!a.allFinite() || !b.allFinite() || !(width > 0)) return;
  const double r = 0.5 * width, alpha = std::clamp(opacity, 0.0, 1.0);
  const int xmin = std::max(0, static_cast<int>(std::floor(std::min(a.x(), b.x()) - r)));
  const int xmax = std::min(image.width - 1, static_cast<int>(std::ceil(std::max(a.x(), b.x()) + r)));
  const int ymin = std::max(0, static_cast<int>(std::floor(std::min(a.y(), b.y()) - r)));
  const int ymax = std::min(image.height - 1, static_cast<int>(std::ceil(std::max(a.y(), b.y()) + r)));
  const Eigen::Vector2d d = b - a;
  const double len2 = d.squaredNorm();
  for (int y = ymin; y <= ymax; ++y)
    for (int x = xmin; x <= xmax; ++x) {
      const Eigen::Vector2d p(x + 0.5, y + 0.5);
      const double t = len2 > 0 ? std::clamp((p - a).dot(d) / len2, 0.0, 1.0) : 0.0;
      if ((p - (a + t * d)).squaredNorm() > r * r) continue;
      unsigned char* out = &image.rgb[(static_cast<size_t>(y) * image.width + x) * 3];
      for (int ch = 0; ch < 3; ++ch)
        out[ch] = static_cast<unsigned char>(
            std::lround((1 - alpha) * out[ch] + alpha * color[static_cast<size_t>(ch)]));
    }
}

Image downsample(const Image& image, int factor) {
  if (factor < 1 || image.width % factor || image.height % factor)
    throw InvalidInputError("downsample: the factor must divide the image size");
  Image out;
  out.width = image.width / factor;
  out.height = image.height / factor;
  out.rgb.assign(static_cast<size_t>(out.width) * out.height * 3, 0);
  const int n = factor * factor;
  for (int y = 0; y < out.height; ++y)
    for (int x = 0; x < out.width; ++x)
      for (int ch = 0; ch < 3; ++ch) {
        int sum = 0;
        for (int sy = 0; sy < factor; ++sy)
          for (int sx = 0; sx < factor; ++sx)
            sum += image.rgb[(static_cast<size_t>(y * factor + sy) * image.width + (x * factor + sx)) * 3 + ch];
        out.rgb[(static_cast<size_t>(y) * out.width + x) * 3 + ch] = static_cast<unsigned char>((sum + n / 2) / n);
      }
  return out;
}

std::string encode_png(const Image& image) {
  if (image.width <= 0 || image.height <= 0 ||
      image.rgb.size() != static_cast<size_t>(image.width) * image.height * 3)
    throw InvalidInputError("encode_png: the pixel buffer does not match the image size");
  // Filtered scanlines: filter type 0 (none) before each row.
  const size_t row = static_cast<size_t>(image.width) * 3;
  std::string raw;
  raw.reserve((row + 1) * image.height);
  for (int y = 0; y < image.height; ++y) {
    raw.push_back('\0');
    raw.append(reinterpret_cast<const char*>(image.rgb.data() + y * row), row);
  }
  // zlib stream: header (deflate, 32K window, no dictionary, check bits), stored blocks, Adler-32.
  std::string z;
  z.reserve(raw.size() + raw.size() / 65535 * 5 + 16);
  z.push_back(static_cast<char>(0x78));
  z.push_back(static_cast<char>(0x01));
  size_t pos = 0;
  do {
    const size_t len = std::min<size_t>(65535, raw.size() - pos);
    const bool last = pos + len == raw.size();
    z.push_back(last ? '\x01' : '\x00');
    z.push_back(static_cast<char>(len & 0xFF));
    z.push_back(static_cast<char>((len >> 8) & 0xFF));
    z.push_back(static_cast<char>(~len & 0xFF));
    z.push_back(static_cast<char>((~len >> 8) & 0xFF));
    z.append(raw, pos, len);
    pos += len;
  } while (pos < raw.size());
  put_u32_be(z, adler32(raw));

  std::string png("\x89PNG\r\n\x1a\n", 8);
  std::string ihdr;
  put_u32_be(ihdr, static_cast<uint32_t>(image.width));
  put_u32_be(ihdr, static_cast<uint32_t>(image.height));
  ihdr.push_back('\x08');  // bit depth
  ihdr.push_back('\x02');  // color type: RGB
  ihdr.push_back('\x00');  // compression: deflate
  ihdr.push_back('\x00');  // filter method 0
  ihdr.push_back('\x00');  // no interlace
  put_chunk(png, "IHDR", ihdr);
  put_chunk(png, "IDAT", z);
  put_chunk(png, "IEND", std::string());
  return png;
}

void render_png(const std::string& path, const TriMesh& mesh,
                const std::vector<std::array<unsigned char, 3>>& face_colors,
                const RenderOptions& options) {
  write_file_atomic(path, encode_png(render_image(mesh, face_colors, options)));
}

}  // namespace paragraph::report
