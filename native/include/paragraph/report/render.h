#pragma once
// A dependency-free software rasterizer for pictures of results: orthographic views, z-buffer,
// flat Lambert shading with a headlight, dark outlines where the face color changes, and a PNG
// encoder (stored deflate blocks, so no zlib).
#include <array>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "paragraph/mesh/mesh.h"

namespace paragraph::report {

struct RenderView {
  double azimuth_deg = 30;    // rotation of the camera around the up axis
  double elevation_deg = 15;  // camera height above the horizon
};

struct RenderOptions {
  int width = 1024;   // whole picture; the views are panels side by side
  int height = 512;
  // Up direction of the pictures. Default: the longest axis of the bounding box (the default
  // height direction, so that height bands appear horizontal).
  std::optional<Eigen::Vector3d> up;
  // One panel per view; default two three-quarter views, from the front and from the back.
  std::vector<RenderView> views = {{30, 15}, {210, 15}};
  int supersampling = 2;        // samples per pixel along each axis (1..4)
  double ambient = 0.35;        // light = ambient + (1 - ambient) * |n . view|
  // Thin dark triangle edges: drawn when the mean projected edge is at least this many pixels
  // (so only for coarse meshes); <= 0 never.
  double edges_min_pixels = 6.0;
  bool outlines = true;         // dark lines where the face color changes and at silhouettes
  std::array<unsigned char, 3> background = {255, 255, 255};
};

// An RGB image, row-major from the top-left, 3 bytes per pixel.
struct Image {
  int width = 0, height = 0;
  std::vector<unsigned char> rgb;
};

// Renders the mesh with one color per face. Throws InvalidInputError if face_colors does not
// have one entry per face, the mesh has no faces, or the sizes are not positive.
Image render_image(const TriMesh& mesh, const std::vector<std::array<unsigned char, 3>>& face_colors,
                   const RenderOptions& options = {});

// 2D drawing into an image, in pixel coordinates (x right, y down; pixel (i, j) covers
// [i, i + 1) x [j, j + 1) and is sampled at its centre). Parts outside the image are clipped.
// An image of the given size filled with one color. Throws InvalidInputError if a size is not
// positive.
Image blank_image(int width, int height, const std::array<unsigned char, 3>& color);
// Fills the triangle (either orientation; degenerate ones draw nothing) with a flat color.
void fill_triangle(Image& image, const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                   const Eigen::Vector2d& c, const std::array<unsigned char, 3>& color);
// A segment `width` pixels wide, round ends, blended over the image with `opacity` in [0, 1].
void draw_segment(Image& image, const Eigen::Vector2d& a, const Eigen::Vector2d& b, double width,
                  const std::array<unsigned char, 3>& color, double opacity = 1.0);
// Box-filter reduction by an integer factor (supersampling); width and height must divide.
Image downsample(const Image& image, int factor);

// PNG file bytes of an image (8-bit RGB, uncompressed deflate, CRC-32 and Adler-32 checked).
std::string encode_png(const Image& image);

// render_image + encode_png, written atomically (write_file_atomic). Throws IOError.
void render_png(const std::string& path, const TriMesh& mesh,
                const std::vector<std::array<unsigned char, 3>>& face_colors,
                const RenderOptions& options = {});

}  // namespace paragraph::report
