// Offscreen rendering through OSMesa: the only file that sees OpenGL.
#include "pinna/render.hpp"

#include <GL/gl.h>
#include <GL/osmesa.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "pinna/parallel.hpp"

#define STB_IMAGE_WRITE_IMPLEMENTATION
#define STBI_WRITE_NO_STDIO
#include <stb/stb_image_write.h>
#include <stb/stb_easy_font.h>

namespace pinna {

bool viewFromName(const std::string& name, View& view) {
  if (name == "lateral") view = View::Lateral;
  else if (name == "medial") view = View::Medial;
  else if (name == "front") view = View::Front;
  else if (name == "top") view = View::Top;
  else if (name == "three-quarter") view = View::ThreeQuarter;
  else if (name == "back") view = View::Back;
  else return false;
  return true;
}

namespace {

// Direction toward the viewer and screen up, in model axes (x forward, y
// toward the left of the head, z up). Lateral looks at a right ear from
// outside the head.
void camera(View v, Vec3& toViewer, Vec3& up) {
  up = Vec3(0, 0, 1);
  switch (v) {
    case View::Lateral: toViewer = Vec3(0, -1, 0); break;
    case View::Medial: toViewer = Vec3(0, 1, 0); break;
    case View::Front: toViewer = Vec3(1, 0, 0); break;
    case View::Top: toViewer = Vec3(0, 0, 1), up = Vec3(1, 0, 0); break;
    case View::ThreeQuarter: toViewer = glm::normalize(Vec3(0.55, -0.75, 0.35)); break;
    case View::Back: toViewer = glm::normalize(Vec3(-0.8, -0.45, 0.25)); break;
  }
}

// Ambient occlusion: the share of the sky each vertex sees past the rest of
// the model, cosine-weighted, so that hollows (the conchae, the canal, the
// fossae) darken as they do under daylight rather than shining like open
// faces under the lamps. It is taken from height maps of the model along
// kSkyDirections directions spread evenly over the sphere (a Fibonacci
// lattice: the same every run): a vertex is lit from a direction when it
// faces it and nothing in that direction's map stands above it. The maps
// are drawn here rather than by OpenGL: Mesa's software rasterizer took
// about 140 ms a map for the default ear's 584,896 triangles, nearly all
// of them smaller than a map's pixel.
constexpr int kSkyDirections = 128;
constexpr int kSkyPixels = 512;  // per side of each height map

Vec3 skyDirection(int i) {
  const double golden = kPi * (3 - std::sqrt(5.0));
  double z = 1 - (i + 0.5) * 2.0 / kSkyDirections, r = std::sqrt(std::max(0.0, 1 - z * z));
  return Vec3(r * std::cos(golden * i), r * std::sin(golden * i), z);
}

std::vector<float> skyShare(const Mesh& tri, int threads) {
  const size_t nv = tri.positions.size();
  // Area-weighted vertex normals.
  std::vector<Vec3> vn(nv, Vec3(0));
  for (size_t k = 0; k + 2 < tri.faceVerts.size(); k += 3) {
    const Vec3 &a = tri.positions[tri.faceVerts[k]], &b = tri.positions[tri.faceVerts[k + 1]],
               &c = tri.positions[tri.faceVerts[k + 2]];
    Vec3 n = glm::cross(b - a, c - a);
    for (int i = 0; i < 3; ++i) vn[static_cast<size_t>(tri.faceVerts[k + i])] += n;
  }
  for (Vec3& n : vn) {
    double l = glm::length(n);
    n = l > 0 ? n / l : Vec3(0);
  }
  Vec3 lo(1e300), hi(-1e300);
  for (const Vec3& p : tri.positions) lo = glm::min(lo, p), hi = glm::max(hi, p);
  const Vec3 centre = 0.5 * (lo + hi);
  const double radius = std::max(0.5 * glm::length(hi - lo), 1e-3) * 1.02;
  const double scale = kSkyPixels / (2 * radius), pixel = 1 / scale;
  std::vector<Vec3> dirs(kSkyDirections);
  for (int i = 0; i < kSkyDirections; ++i) dirs[static_cast<size_t>(i)] = skyDirection(i);
  // lit[i][v]: vertex v sees direction i's sky. Each direction writes its own.
  std::vector<std::vector<bool>> lit(kSkyDirections);
  parallelFor(kSkyDirections, resolveThreads(threads), [&](size_t i) {
    const Vec3 d = dirs[i];
    const Vec3 side = std::abs(d.z) < 0.9 ? Vec3(0, 0, 1) : Vec3(1, 0, 0);
    const Vec3 u = glm::normalize(glm::cross(side, d)), w = glm::cross(d, u);
    // Each vertex in map pixels (pixel centres at whole numbers) and height.
    std::vector<Vec3> m(nv);
    for (size_t v = 0; v < nv; ++v) {
      Vec3 q = tri.positions[v] - centre;
      m[v] = Vec3((glm::dot(q, u) + radius) * scale - 0.5, (glm::dot(q, w) + radius) * scale - 0.5, glm::dot(q, d));
    }
    std::vector<float> top(static_cast<size_t>(kSkyPixels) * kSkyPixels, -1e30f);
    for (size_t k = 0; k + 2 < tri.faceVerts.size(); k += 3) {
      const Vec3 &a = m[static_cast<size_t>(tri.faceVerts[k])], &b = m[static_cast<size_t>(tri.faceVerts[k + 1])],
                 &c = m[static_cast<size_t>(tri.faceVerts[k + 2])];
      int x0 = std::max(0, static_cast<int>(std::ceil(std::min({a.x, b.x, c.x}))));
      int x1 = std::min(kSkyPixels - 1, static_cast<int>(std::floor(std::max({a.x, b.x, c.x}))));
      int y0 = std::max(0, static_cast<int>(std::ceil(std::min({a.y, b.y, c.y}))));
      int y1 = std::min(kSkyPixels - 1, static_cast<int>(std::floor(std::max({a.y, b.y, c.y}))));
      if (x0 > x1 || y0 > y1) continue;
      double area = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
      if (std::abs(area) < 1e-12) continue;
      for (int py = y0; py <= y1; ++py)
        for (int px = x0; px <= x1; ++px) {
          // Barycentric weights of the pixel centre; inside when all are >= 0.
          double wa = ((b.x - px) * (c.y - py) - (b.y - py) * (c.x - px)) / area;
          double wb = ((c.x - px) * (a.y - py) - (c.y - py) * (a.x - px)) / area;
          double wc = 1 - wa - wb;
          if (wa < 0 || wb < 0 || wc < 0) continue;
          float h = static_cast<float>(wa * a.z + wb * b.z + wc * c.z);
          float& t = top[static_cast<size_t>(py) * kSkyPixels + px];
          t = std::max(t, h);
        }
    }
    lit[i].assign(nv, false);
    for (size_t v = 0; v < nv; ++v) {
      double facing = glm::dot(vn[v], d);
      if (facing <= 0.05) continue;
      int px = static_cast<int>(std::lround(m[v].x)), py = static_cast<int>(std::lround(m[v].y));
      px = std::clamp(px, 0, kSkyPixels - 1), py = std::clamp(py, 0, kSkyPixels - 1);
      // The slack a pixel's width of the vertex's own slope needs.
      double slack = std::min(0.1 + 1.5 * pixel * std::sqrt(1 - facing * facing) / facing, 2.0);
      lit[i][v] = m[v].z >= top[static_cast<size_t>(py) * kSkyPixels + px] - slack;
    }
  });
  std::vector<float> share(nv, 1.0f);
  for (size_t v = 0; v < nv; ++v) {
    double seen = 0, weight = 0;
    for (size_t i = 0; i < dirs.size(); ++i) {
      double facing = glm::dot(vn[v], dirs[i]);
      if (facing <= 0.05) continue;
      weight += facing;
      if (lit[i][v]) seen += facing;
    }
    if (weight > 0) share[v] = static_cast<float>(seen / weight);
  }
  return share;
}

void writeToString(void* ctx, void* data, int size) {
  static_cast<std::string*>(ctx)->append(static_cast<const char*>(data), static_cast<size_t>(size));
}

}  // namespace

bool renderImage(const Mesh& mesh, const RenderOptions& o, Image& out, std::string& error) {
  if (o.width < kMinRenderSize || o.height < kMinRenderSize || o.width > kMaxRenderSize ||
      o.height > kMaxRenderSize) {
    error = "picture size must be from 16x16 to 4096x4096";
    return false;
  }
  if (mesh.faceSizes.empty()) {
    error = "nothing to render";
    return false;
  }
  Mesh tri = triangulated(mesh);
  std::vector<float> sky = skyShare(tri, o.threads);
  const int ss = 2;  // supersampling
  const int W = o.width * ss, H = o.height * ss;
  OSMesaContext ctx = OSMesaCreateContextExt(OSMESA_RGBA, 24, 0, 0, nullptr);
  if (!ctx) {
    error = "cannot create an OSMesa context";
    return false;
  }
  std::vector<unsigned char> buf(static_cast<size_t>(W) * H * 4);
  if (!OSMesaMakeCurrent(ctx, buf.data(), GL_UNSIGNED_BYTE, W, H)) {
    OSMesaDestroyContext(ctx);
    error = "cannot make the OSMesa context current";
    return false;
  }
  Vec3 toViewer(0, -1, 0), up(0, 0, 1);
  camera(o.view, toViewer, up);
  if (o.leftEar && o.view != View::Front && o.view != View::Top) toViewer.y = -toViewer.y;
  Vec3 d = -toViewer;
  Vec3 right = glm::normalize(glm::cross(d, up));
  Vec3 sup = glm::cross(right, d);

  std::vector<Vec3> normals = cornerNormals(tri, 50.0 * kPi / 180.0);
  std::vector<float> vp, vn, vc;
  vp.reserve(tri.faceVerts.size() * 3);
  vn.reserve(tri.faceVerts.size() * 3);
  vc.reserve(tri.faceVerts.size() * 4);
  const float skin[] = {0.90f, 0.68f, 0.58f, 1.0f};
  double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
  for (size_t c = 0; c < tri.faceVerts.size(); ++c) {
    const Vec3& p = tri.positions[tri.faceVerts[c]];
    double v[3] = {glm::dot(p, right), glm::dot(p, sup), glm::dot(p, toViewer)};
    for (int k = 0; k < 3; ++k) {
      vp.push_back(static_cast<float>(v[k]));
      lo[k] = std::min(lo[k], v[k]);
      hi[k] = std::max(hi[k], v[k]);
    }
    const Vec3& n = normals[c];
    vn.push_back(static_cast<float>(glm::dot(n, right)));
    vn.push_back(static_cast<float>(glm::dot(n, sup)));
    vn.push_back(static_cast<float>(glm::dot(n, toViewer)));
    // A hollow that sees none of the sky keeps a third of the skin's light.
    float lit = 0.33f + 0.67f * sky[static_cast<size_t>(tri.faceVerts[c])];
    for (int k = 0; k < 3; ++k) vc.push_back(skin[k] * lit);
    vc.push_back(1.0f);
  }
  // Frame the model: 8% margin, square pixels.
  double cx = 0.5 * (lo[0] + hi[0]), cy = 0.5 * (lo[1] + hi[1]);
  double hw = 0.5 * (hi[0] - lo[0]) * 1.08, hh = 0.5 * (hi[1] - lo[1]) * 1.08;
  double aspect = double(W) / H;
  if (hw / hh > aspect) hh = hw / aspect;
  else hw = hh * aspect;
  double depth = std::max(hi[2] - lo[2], 1.0);

  glViewport(0, 0, W, H);
  glClearColor(0.97f, 0.97f, 0.97f, 1.0f);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glMatrixMode(GL_PROJECTION);
  glLoadIdentity();
  glOrtho(cx - hw, cx + hw, cy - hh, cy + hh, -(hi[2] + depth), -(lo[2] - depth));
  glMatrixMode(GL_MODELVIEW);
  glLoadIdentity();
  glEnable(GL_DEPTH_TEST);
  glEnable(GL_CULL_FACE);
  glCullFace(GL_BACK);
  glShadeModel(GL_SMOOTH);
  glEnable(GL_NORMALIZE);
  glEnable(GL_LIGHTING);
  // Key light from the upper left front, a cooler fill from the right, warm ambient.
  const GLfloat keyDir[] = {-0.45f, 0.55f, 0.70f, 0.0f}, keyCol[] = {0.80f, 0.76f, 0.72f, 1.0f};
  const GLfloat keySpec[] = {0.12f, 0.11f, 0.10f, 1.0f};
  const GLfloat fillDir[] = {0.70f, -0.25f, 0.55f, 0.0f}, fillCol[] = {0.30f, 0.31f, 0.34f, 1.0f};
  const GLfloat black[] = {0, 0, 0, 1};
  const GLfloat ambient[] = {0.30f, 0.25f, 0.23f, 1.0f};
  glEnable(GL_LIGHT0);
  glLightfv(GL_LIGHT0, GL_POSITION, keyDir);
  glLightfv(GL_LIGHT0, GL_DIFFUSE, keyCol);
  glLightfv(GL_LIGHT0, GL_SPECULAR, keySpec);
  glEnable(GL_LIGHT1);
  glLightfv(GL_LIGHT1, GL_POSITION, fillDir);
  glLightfv(GL_LIGHT1, GL_DIFFUSE, fillCol);
  glLightfv(GL_LIGHT1, GL_SPECULAR, black);
  glLightModelfv(GL_LIGHT_MODEL_AMBIENT, ambient);
  const GLfloat spec[] = {0.35f, 0.30f, 0.28f, 1.0f};
  glColorMaterial(GL_FRONT, GL_AMBIENT_AND_DIFFUSE);
  glEnable(GL_COLOR_MATERIAL);
  glMaterialfv(GL_FRONT, GL_SPECULAR, spec);
  glMaterialf(GL_FRONT, GL_SHININESS, 14.0f);
  glEnableClientState(GL_VERTEX_ARRAY);
  glEnableClientState(GL_NORMAL_ARRAY);
  glEnableClientState(GL_COLOR_ARRAY);
  glVertexPointer(3, GL_FLOAT, 0, vp.data());
  glNormalPointer(GL_FLOAT, 0, vn.data());
  glColorPointer(4, GL_FLOAT, 0, vc.data());
  glDrawArrays(GL_TRIANGLES, 0, static_cast<GLsizei>(vp.size() / 3));
  glFinish();
  bool glOk = glGetError() == GL_NO_ERROR;
  OSMesaDestroyContext(ctx);
  if (!glOk) {
    error = "OpenGL reported an error while drawing";
    return false;
  }
  // Box-filter down to the requested size and flip: GL's origin is bottom-left.
  out.width = o.width;
  out.height = o.height;
  std::vector<unsigned char>& img = out.rgb;
  img.assign(static_cast<size_t>(o.width) * o.height * 3, 0);
  for (int y = 0; y < o.height; ++y)
    for (int x = 0; x < o.width; ++x)
      for (int c = 0; c < 3; ++c) {
        int sum = 0;
        for (int sy = 0; sy < ss; ++sy)
          for (int sx = 0; sx < ss; ++sx)
            sum += buf[(static_cast<size_t>(H - 1 - (y * ss + sy)) * W + static_cast<size_t>(x * ss + sx)) * 4 + c];
        img[(static_cast<size_t>(y) * o.width + x) * 3 + c] = static_cast<unsigned char>(sum / (ss * ss));
      }
  return true;
}

bool encodePng(const Image& img, std::string& png, std::string& error) {
  png.clear();
  if (img.width <= 0 || img.height <= 0 ||
      img.rgb.size() != static_cast<size_t>(img.width) * static_cast<size_t>(img.height) * 3 ||
      !stbi_write_png_to_func(writeToString, &png, img.width, img.height, 3, img.rgb.data(), img.width * 3)) {
    error = "PNG encoding failed";
    return false;
  }
  return true;
}

bool renderPng(const Mesh& mesh, const RenderOptions& o, std::string& png, std::string& error) {
  Image img;
  return renderImage(mesh, o, img, error) && encodePng(img, png, error);
}

Image contactSheet(const std::vector<Image>& cells, const std::vector<std::string>& labels, int columns) {
  Image sheet;
  if (cells.empty()) return sheet;
  int cw = 0, ch = 0;
  for (const Image& c : cells) cw = std::max(cw, c.width), ch = std::max(ch, c.height);
  int cols = std::max(1, std::min(columns, static_cast<int>(cells.size())));
  int rows = (static_cast<int>(cells.size()) + cols - 1) / cols;
  sheet.width = cols * cw;
  sheet.height = rows * ch;
  sheet.rgb.assign(static_cast<size_t>(sheet.width) * sheet.height * 3, 247);  // the render's background
  for (size_t i = 0; i < cells.size(); ++i) {
    const Image& c = cells[i];
    int ox = static_cast<int>(i) % cols * cw, oy = static_cast<int>(i) / cols * ch;
    for (int y = 0; y < c.height; ++y)
      std::copy_n(&c.rgb[static_cast<size_t>(y) * c.width * 3], static_cast<size_t>(c.width) * 3,
                  &sheet.rgb[(static_cast<size_t>(oy + y) * sheet.width + ox) * 3]);
    if (i >= labels.size() || labels[i].empty()) continue;
    // The label, top left of its cell: stb_easy_font's quads, scaled up to be read.
    std::string text = labels[i].substr(0, 60);
    std::vector<char> quads(64 * 1024);
    int n = stb_easy_font_print(0, 0, text.data(), nullptr, quads.data(), static_cast<int>(quads.size()));
    const int scale = std::max(1, ch / 200);
    const float* q = reinterpret_cast<const float*>(quads.data());
    for (int k = 0; k < n; ++k) {  // each quad is 4 vertices of x, y, z, colour (16 bytes)
      const float* v = q + static_cast<size_t>(k) * 16;
      int x0 = static_cast<int>(v[0]), y0 = static_cast<int>(v[1]);
      int x1 = static_cast<int>(v[8]), y1 = static_cast<int>(v[9]);
      for (int y = y0 * scale; y < y1 * scale; ++y)
        for (int x = x0 * scale; x < x1 * scale; ++x) {
          int px = ox + 8 + x, py = oy + 8 + y;
          if (px < ox || px >= ox + cw || py < oy || py >= oy + ch) continue;
          unsigned char* d = &sheet.rgb[(static_cast<size_t>(py) * sheet.width + px) * 3];
          d[0] = d[1] = d[2] = 60;
        }
    }
  }
  return sheet;
}

}  // namespace pinna
