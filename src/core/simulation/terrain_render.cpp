#include "wide_baseline_stereo/simulation/terrain_simulator.h"

#include "terrain_world_impl.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

namespace wide_baseline_stereo {
namespace {

constexpr double kDegToRad = M_PI / 180.0;
constexpr double kNearPlane = 0.05;  // m
constexpr int kBlock = 16;           // cells per culling block side
constexpr double kExposure = 300.0;  // DN per unit radiance at gain 1
const float kInfinity = std::numeric_limits<float>::infinity();

// A depth buffer on a grid whose node (i, j) sits at pixel coordinates
// ((j + 0.5) / scale - 0.5, (i + 0.5) / scale - 0.5); scale 1 puts nodes on pixel centres.
struct DepthBuffer {
  int scale = 1;
  cv::Mat depth;  // CV_32F, +inf where empty
  cv::Mat level;  // CV_8U, mesh level of the surface
  DepthBuffer(int width, int height, int buffer_scale)
      : scale(buffer_scale),
        depth(height * buffer_scale, width * buffer_scale, CV_32F, cv::Scalar(kInfinity)),
        level(height * buffer_scale, width * buffer_scale, CV_8U, cv::Scalar(0)) {}
};

struct ScreenVertex {
  double x, y;      // buffer grid coordinates (double: clipped vertices project far outside)
  double inverse_z; // 1 / depth: affine in screen space, so interpolating it is exact
};

// Rasterises one triangle whose vertices are in front of the near plane. Perspective-correct
// depth: 1/z is interpolated with screen-space barycentrics.
void Rasterize(const ScreenVertex v[3], uint8_t level, DepthBuffer* buffer) {
  const double area = (v[1].x - v[0].x) * (v[2].y - v[0].y) - (v[1].y - v[0].y) * (v[2].x - v[0].x);
  if (std::abs(area) < 1e-12) return;
  const int width = buffer->depth.cols;
  const int height = buffer->depth.rows;
  const int x0 = std::max(0, static_cast<int>(std::ceil(std::min({v[0].x, v[1].x, v[2].x}))));
  const int x1 = std::min(width - 1, static_cast<int>(std::floor(std::max({v[0].x, v[1].x, v[2].x}))));
  const int y0 = std::max(0, static_cast<int>(std::ceil(std::min({v[0].y, v[1].y, v[2].y}))));
  const int y1 = std::min(height - 1, static_cast<int>(std::floor(std::max({v[0].y, v[1].y, v[2].y}))));
  if (x0 > x1 || y0 > y1) return;
  const double inverse_area = 1.0 / area;
  // Edge function of edge (a, b) at p: (b - a) x (p - a); w_k belongs to the vertex opposite.
  auto edge = [](const ScreenVertex& a, const ScreenVertex& b, double px, double py) {
    return (b.x - a.x) * (py - a.y) - (b.y - a.y) * (px - a.x);
  };
  const double step_x[3] = {-(v[2].y - v[1].y), -(v[0].y - v[2].y), -(v[1].y - v[0].y)};
  for (int y = y0; y <= y1; ++y) {
    double w[3] = {edge(v[1], v[2], x0, y), edge(v[2], v[0], x0, y), edge(v[0], v[1], x0, y)};
    float* depth_row = buffer->depth.ptr<float>(y);
    uint8_t* level_row = buffer->level.ptr<uint8_t>(y);
    for (int x = x0; x <= x1; ++x) {
      const double b0 = w[0] * inverse_area;
      const double b1 = w[1] * inverse_area;
      const double b2 = w[2] * inverse_area;
      // Inside, with a small inclusive margin so that shared edges leave no gaps.
      if (b0 >= -1e-9 && b1 >= -1e-9 && b2 >= -1e-9) {
        const double inverse_z = b0 * v[0].inverse_z + b1 * v[1].inverse_z + b2 * v[2].inverse_z;
        const float z = static_cast<float>(1.0 / inverse_z);
        if (z < depth_row[x]) {
          depth_row[x] = z;
          level_row[x] = level;
        }
      }
      w[0] += step_x[0];
      w[1] += step_x[1];
      w[2] += step_x[2];
    }
  }
}

struct Camera {
  double fx, fy, cx, cy;
  int width, height;
  Eigen::Matrix3d camera_from_world_rotation;
  Eigen::Vector3d camera_from_world_translation;
};

ScreenVertex Project(const Camera& camera, const Eigen::Vector3d& p, int scale) {
  const double inverse_z = 1.0 / p.z();
  const double u = camera.fx * p.x() * inverse_z + camera.cx;
  const double v = camera.fy * p.y() * inverse_z + camera.cy;
  return {(u + 0.5) * scale - 0.5, (v + 0.5) * scale - 0.5, inverse_z};
}

void DrawTriangle(const Camera& camera, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                  const Eigen::Vector3d& c, uint8_t level, DepthBuffer* samples,
                  DepthBuffer* centres) {
  // Back faces of the height field are hidden by front faces; skip them.
  if ((b - a).cross(c - a).dot(a) >= 0.0) return;
  const Eigen::Vector3d in[3] = {a, b, c};
  int behind = 0;
  for (const auto& p : in) behind += p.z() < kNearPlane;
  if (behind == 3) return;
  // Clip against the near plane (Sutherland-Hodgman), then fan into triangles.
  Eigen::Vector3d polygon[4];
  int count = 0;
  if (behind == 0) {
    polygon[0] = a;
    polygon[1] = b;
    polygon[2] = c;
    count = 3;
  } else {
    for (int i = 0; i < 3; ++i) {
      const Eigen::Vector3d& p = in[i];
      const Eigen::Vector3d& q = in[(i + 1) % 3];
      const bool p_in = p.z() >= kNearPlane;
      const bool q_in = q.z() >= kNearPlane;
      if (p_in) polygon[count++] = p;
      if (p_in != q_in) polygon[count++] = p + (q - p) * ((kNearPlane - p.z()) / (q.z() - p.z()));
    }
  }
  for (int k = 1; k + 1 < count; ++k) {
    const ScreenVertex s[3] = {Project(camera, polygon[0], samples->scale),
                               Project(camera, polygon[k], samples->scale),
                               Project(camera, polygon[k + 1], samples->scale)};
    Rasterize(s, level, samples);
    const ScreenVertex t[3] = {Project(camera, polygon[0], 1), Project(camera, polygon[k], 1),
                               Project(camera, polygon[k + 1], 1)};
    Rasterize(t, level, centres);
  }
}

// True when the box lies entirely outside one plane of the view frustum.
bool OutsideFrustum(const Camera& camera, const Eigen::Vector3d corners[8]) {
  const double margin = 2.0;  // px
  int outside[5] = {0, 0, 0, 0, 0};
  for (int k = 0; k < 8; ++k) {
    const Eigen::Vector3d& p = corners[k];
    outside[0] += p.z() < kNearPlane;
    // Side planes through the camera centre, in homogeneous form (valid for any sign of z).
    outside[1] += camera.fx * p.x() + (camera.cx + margin) * p.z() < 0;
    outside[2] += camera.fx * p.x() + (camera.cx - camera.width + 1 - margin) * p.z() > 0;
    outside[3] += camera.fy * p.y() + (camera.cy + margin) * p.z() < 0;
    outside[4] += camera.fy * p.y() + (camera.cy - camera.height + 1 - margin) * p.z() > 0;
  }
  return std::any_of(std::begin(outside), std::end(outside), [](int n) { return n == 8; });
}

void RasterizeWorld(const TerrainWorld& world, const Camera& camera, DepthBuffer* samples,
                    DepthBuffer* centres) {
  const auto& levels = world.levels();
  std::vector<Eigen::Vector3d> vertices((kBlock + 1) * (kBlock + 1));
  for (size_t l = 0; l < levels.size(); ++l) {
    const TerrainWorld::Level& level = levels[l];
    for (int br = 0; br < level.ny; br += kBlock) {
      for (int bc = 0; bc < level.nx; bc += kBlock) {
        const int r1 = std::min(br + kBlock, level.ny);
        const int c1 = std::min(bc + kBlock, level.nx);
        if (level.InHole(br, bc) && level.InHole(r1 - 1, c1 - 1)) continue;
        float z_low = kInfinity, z_high = -kInfinity;
        for (int r = br; r <= r1; ++r) {
          for (int c = bc; c <= c1; ++c) {
            const float h = static_cast<float>(level.H(r, c));
            z_low = std::min(z_low, h);
            z_high = std::max(z_high, h);
          }
        }
        const double xs[2] = {level.x0 + bc * level.cell, level.x0 + c1 * level.cell};
        const double ys[2] = {level.y0 + br * level.cell, level.y0 + r1 * level.cell};
        const double zs[2] = {z_low, z_high};
        Eigen::Vector3d corners[8];
        for (int k = 0; k < 8; ++k) {
          corners[k] = camera.camera_from_world_rotation *
                           Eigen::Vector3d(xs[k & 1], ys[(k >> 1) & 1], zs[k >> 2]) +
                       camera.camera_from_world_translation;
        }
        if (OutsideFrustum(camera, corners)) continue;
        const int columns = c1 - bc + 1;
        for (int r = br; r <= r1; ++r) {
          for (int c = bc; c <= c1; ++c) {
            vertices[(r - br) * columns + (c - bc)] =
                camera.camera_from_world_rotation *
                    Eigen::Vector3d(level.x0 + c * level.cell, level.y0 + r * level.cell,
                                    level.H(r, c)) +
                camera.camera_from_world_translation;
          }
        }
        for (int r = br; r < r1; ++r) {
          for (int c = bc; c < c1; ++c) {
            if (level.InHole(r, c)) continue;
            const Eigen::Vector3d& p00 = vertices[(r - br) * columns + (c - bc)];
            const Eigen::Vector3d& p10 = vertices[(r - br) * columns + (c - bc + 1)];
            const Eigen::Vector3d& p01 = vertices[(r - br + 1) * columns + (c - bc)];
            const Eigen::Vector3d& p11 = vertices[(r - br + 1) * columns + (c - bc + 1)];
            // The diagonal (c, r)-(c + 1, r + 1), as TerrainWorld::MeshHeight assumes.
            DrawTriangle(camera, p00, p10, p11, static_cast<uint8_t>(l), samples, centres);
            DrawTriangle(camera, p00, p11, p01, static_cast<uint8_t>(l), samples, centres);
          }
        }
      }
    }
  }
}

cv::Vec3f InterpolatedNormal(const TerrainWorld::Level& level, double x, double y) {
  const double u = std::clamp((x - level.x0) / level.cell, 0.0, level.nx - 1e-9);
  const double v = std::clamp((y - level.y0) / level.cell, 0.0, level.ny - 1e-9);
  const int c = static_cast<int>(u);
  const int r = static_cast<int>(v);
  const float tu = static_cast<float>(u - c);
  const float tv = static_cast<float>(v - r);
  const int stride = level.nx + 1;
  const size_t i = static_cast<size_t>(r) * stride + c;
  const cv::Vec3f n = (1 - tu) * (1 - tv) * level.normal[i] + tu * (1 - tv) * level.normal[i + 1] +
                      (1 - tu) * tv * level.normal[i + stride] + tu * tv * level.normal[i + stride + 1];
  return n / std::max(1e-6, cv::norm(n));
}

// Renders an undistorted image of `size` with principal point (cx, cy).
void RenderPinhole(const TerrainWorld& world, const CameraOptions& options,
                   const Eigen::Isometry3d& world_from_camera, double cx, double cy,
                   const cv::Size& size, cv::Mat* radiance, cv::Mat* depth) {
  const Eigen::Matrix3d K = options.K();
  Camera camera{K(0, 0), K(1, 1), cx, cy, size.width, size.height,
                world_from_camera.rotation().transpose(),
                -world_from_camera.rotation().transpose() * world_from_camera.translation()};
  const int scale = options.supersampling;
  DepthBuffer samples(size.width, size.height, scale);
  DepthBuffer centres(size.width, size.height, 1);
  RasterizeWorld(world, camera, &samples, &centres);

  const Eigen::Vector3d sun(std::cos(options.sun_elevation_deg * kDegToRad) *
                                std::cos(options.sun_azimuth_deg * kDegToRad),
                            std::cos(options.sun_elevation_deg * kDegToRad) *
                                std::sin(options.sun_azimuth_deg * kDegToRad),
                            std::sin(options.sun_elevation_deg * kDegToRad));
  const Eigen::Matrix3d rotation = world_from_camera.rotation();
  const Eigen::Vector3d centre = world_from_camera.translation();
  const auto& levels = world.levels();
  *radiance = cv::Mat(size, CV_32FC3, cv::Scalar(0, 0, 0));
  const float inverse_samples = 1.0f / static_cast<float>(scale * scale);
  cv::parallel_for_(cv::Range(0, size.height), [&](const cv::Range& rows) {
    for (int pr = rows.start; pr < rows.end; ++pr) {
      cv::Vec3f* out = radiance->ptr<cv::Vec3f>(pr);
      for (int pc = 0; pc < size.width; ++pc) {
        cv::Vec3f sum(0, 0, 0);
        for (int i = 0; i < scale; ++i) {
          const int sr = pr * scale + i;
          const float* sample_depth = samples.depth.ptr<float>(sr);
          const uint8_t* sample_level = samples.level.ptr<uint8_t>(sr);
          for (int j = 0; j < scale; ++j) {
            const int sc = pc * scale + j;
            const double u = (sc + 0.5) / scale - 0.5;
            const double v = (sr + 0.5) / scale - 0.5;
            const Eigen::Vector3d ray((u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy, 1.0);
            const float z = sample_depth[sc];
            if (!std::isfinite(z)) {
              if (options.sky) {
                const Eigen::Vector3d direction = (rotation * ray).normalized();
                const float elevation = static_cast<float>(std::max(0.0, direction.z()));
                sum += (0.75f - 0.35f * elevation) * cv::Vec3f(0.86f, 0.78f, 0.70f);
              }
              continue;
            }
            const Eigen::Vector3d point = rotation * (z * ray) + centre;
            const TerrainWorld::Level& level = levels[sample_level[sc]];
            const cv::Vec3f normal = InterpolatedNormal(level, point.x(), point.y());
            const double cos_sun = std::max(
                0.0, normal[0] * sun.x() + normal[1] * sun.y() + normal[2] * sun.z());
            const Eigen::Vector3d view = (rotation * ray).normalized();
            const double cos_view = std::max(
                0.15, std::abs(normal[0] * view.x() + normal[1] * view.y() + normal[2] * view.z()));
            // Ground footprint of one sample, larger at grazing incidence.
            const double footprint = z * ray.norm() / (camera.fx * scale) / cos_view;
            const cv::Vec3f albedo = world.Albedo(point, footprint);
            const float light = static_cast<float>(options.ambient + (1.0 - options.ambient) * cos_sun);
            sum += light * albedo;
          }
        }
        out[pc] = sum * inverse_samples;
      }
    }
  });
  *depth = centres.depth.clone();
  depth->setTo(std::numeric_limits<float>::quiet_NaN(), centres.depth == kInfinity);
}

}  // namespace

// ---- options ----

std::vector<OptionField> CameraOptions::Fields() {
  return {{"width", &width},
          {"height", &height},
          {"hfov_deg", &hfov_deg},
          {"k1", &k1},
          {"k2", &k2},
          {"mast_height_m", &mast_height_m},
          {"mast_forward_m", &mast_forward_m},
          {"pan_deg", &pan_deg},
          {"tilt_deg", &tilt_deg},
          {"supersampling", &supersampling},
          {"noise_sigma_dn", &noise_sigma_dn},
          {"exposure_sigma", &exposure_sigma},
          {"sun_azimuth_deg", &sun_azimuth_deg},
          {"sun_elevation_deg", &sun_elevation_deg},
          {"ambient", &ambient},
          {"sky", &sky}};
}

std::string CameraOptions::Check() const {
  if (width < 16 || height < 16 || width > 8192 || height > 8192) {
    return "width and height must be in 16..8192 px";
  }
  if (!(hfov_deg > 1 && hfov_deg < 150)) return "hfov_deg must be in (1, 150)";
  if (supersampling < 1 || supersampling > 4) return "supersampling must be in 1..4";
  if (!(mast_height_m > 0.1)) return "mast_height_m must be > 0.1 m";
  if (!(noise_sigma_dn >= 0 && exposure_sigma >= 0 && exposure_sigma < 0.5)) {
    return "noise_sigma_dn must be >= 0 and exposure_sigma in [0, 0.5)";
  }
  if (!(ambient >= 0 && ambient <= 1)) return "ambient must be in [0, 1]";
  if (!(std::abs(k1) < 1 && std::abs(k2) < 1)) return "|k1| and |k2| must be < 1";
  if (!(sun_elevation_deg > 0 && sun_elevation_deg <= 90)) return "sun_elevation_deg must be in (0, 90]";
  return "";
}

Eigen::Matrix3d CameraOptions::K() const {
  const double f = 0.5 * width / std::tan(0.5 * hfov_deg * kDegToRad);
  Eigen::Matrix3d K;
  K << f, 0, 0.5 * (width - 1), 0, f, 0.5 * (height - 1), 0, 0, 1;
  return K;
}

Eigen::Isometry3d BaseFromCamera(const CameraOptions& camera) {
  // Optical axes in the mast head frame (x forward, y left, z up): z_opt = x, x_opt = -y,
  // y_opt = -z.
  Eigen::Matrix3d head_from_optical;
  head_from_optical << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  const Eigen::Matrix3d base_from_head =
      (Eigen::AngleAxisd(camera.pan_deg * kDegToRad, Eigen::Vector3d::UnitZ()) *
       Eigen::AngleAxisd(camera.tilt_deg * kDegToRad, Eigen::Vector3d::UnitY()))
          .toRotationMatrix();
  Eigen::Isometry3d base_from_camera = Eigen::Isometry3d::Identity();
  base_from_camera.linear() = base_from_head * head_from_optical;
  base_from_camera.translation() = Eigen::Vector3d(camera.mast_forward_m, 0, camera.mast_height_m);
  return base_from_camera;
}

RenderedFrame RenderFrame(const TerrainWorld& world, const CameraOptions& options,
                          const Eigen::Isometry3d& world_from_camera, uint64_t frame_seed) {
  const Eigen::Matrix3d K = options.K();
  const double fx = K(0, 0), cx = K(0, 2), cy = K(1, 2);
  const cv::Size size(options.width, options.height);
  cv::Mat radiance, depth;
  if (options.k1 == 0.0 && options.k2 == 0.0) {
    RenderPinhole(world, options, world_from_camera, cx, cy, size, &radiance, &depth);
  } else {
    // Render an ideal image large enough for the distorted field of view, then resample it
    // along each distorted pixel's ray. Depth there is interpolated, not rasterised.
    auto undistort = [&](double u, double v) {
      const double xd = (u - cx) / fx, yd = (v - cy) / fx;
      double x = xd, y = yd;
      for (int k = 0; k < 20; ++k) {
        const double r2 = x * x + y * y;
        const double factor = 1.0 + options.k1 * r2 + options.k2 * r2 * r2;
        x = xd / factor;
        y = yd / factor;
      }
      return cv::Point2d(fx * x, fx * y);  // offset from the principal point, px
    };
    double half_w = 0, half_h = 0;
    for (int u = 0; u < size.width; u += 8) {
      for (int v : {0, size.height - 1}) half_h = std::max(half_h, std::abs(undistort(u, v).y));
    }
    for (int v = 0; v < size.height; v += 8) {
      for (int u : {0, size.width - 1}) half_w = std::max(half_w, std::abs(undistort(u, v).x));
    }
    for (int u : {0, size.width - 1}) {
      for (int v : {0, size.height - 1}) {
        half_w = std::max(half_w, std::abs(undistort(u, v).x));
        half_h = std::max(half_h, std::abs(undistort(u, v).y));
      }
    }
    const cv::Size ideal(static_cast<int>(2 * std::ceil(half_w) + 5),
                         static_cast<int>(2 * std::ceil(half_h) + 5));
    const double icx = 0.5 * (ideal.width - 1), icy = 0.5 * (ideal.height - 1);
    cv::Mat ideal_radiance, ideal_depth;
    RenderPinhole(world, options, world_from_camera, icx, icy, ideal, &ideal_radiance, &ideal_depth);
    cv::Mat map_x(size, CV_32F), map_y(size, CV_32F);
    for (int v = 0; v < size.height; ++v) {
      for (int u = 0; u < size.width; ++u) {
        const cv::Point2d offset = undistort(u, v);
        map_x.at<float>(v, u) = static_cast<float>(icx + offset.x);
        map_y.at<float>(v, u) = static_cast<float>(icy + offset.y);
      }
    }
    cv::remap(ideal_radiance, radiance, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    // Inverse depth is affine in the image on a plane, so bilinear interpolation of it is exact
    // there. Where the four neighbours are not coplanar (the bilinear cross term is large) or
    // one is sky, the interpolated value is no surface and becomes NaN.
    cv::Mat inverse_depth = 1.0 / ideal_depth;
    const cv::Mat sky = ~(ideal_depth == ideal_depth);
    inverse_depth.setTo(0.0f, sky);
    cv::Mat bad(ideal.height, ideal.width, CV_8U, cv::Scalar(255));
    for (int r = 0; r + 1 < ideal.height; ++r) {
      for (int c = 0; c + 1 < ideal.width; ++c) {
        const float w00 = inverse_depth.at<float>(r, c), w10 = inverse_depth.at<float>(r, c + 1);
        const float w01 = inverse_depth.at<float>(r + 1, c), w11 = inverse_depth.at<float>(r + 1, c + 1);
        const bool any_sky = sky.at<uint8_t>(r, c) || sky.at<uint8_t>(r, c + 1) ||
                             sky.at<uint8_t>(r + 1, c) || sky.at<uint8_t>(r + 1, c + 1);
        bad.at<uint8_t>(r, c) =
            (any_sky || std::abs(w00 - w10 - w01 + w11) > 0.002f * w00) ? 255 : 0;
      }
    }
    cv::Mat interpolated, bad_here;
    cv::remap(inverse_depth, interpolated, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    // The cell of a sample is the one at floor(x), floor(y): shift the map by half a pixel for
    // the nearest lookup.
    cv::Mat cell_x = map_x - 0.5f, cell_y = map_y - 0.5f;
    cv::remap(bad, bad_here, cell_x, cell_y, cv::INTER_NEAREST, cv::BORDER_CONSTANT, cv::Scalar(255));
    depth = 1.0 / interpolated;
    depth.setTo(std::numeric_limits<float>::quiet_NaN(), bad_here);
  }

  cv::RNG random(frame_seed * 2654435761u + 12345u);
  RenderedFrame frame;
  frame.gain = 1.0 + options.exposure_sigma * random.gaussian(1.0);
  frame.depth = depth;
  frame.rgb.create(size, CV_8UC3);
  frame.mono.create(size, CV_8UC1);
  const double scale = kExposure * frame.gain;
  for (int r = 0; r < size.height; ++r) {
    const cv::Vec3f* in = radiance.ptr<cv::Vec3f>(r);
    cv::Vec3b* rgb = frame.rgb.ptr<cv::Vec3b>(r);
    uint8_t* mono = frame.mono.ptr<uint8_t>(r);
    for (int c = 0; c < size.width; ++c) {
      const double luminance = 0.299 * in[c][0] + 0.587 * in[c][1] + 0.114 * in[c][2];
      mono[c] = cv::saturate_cast<uint8_t>(scale * luminance +
                                           options.noise_sigma_dn * random.gaussian(1.0));
      for (int k = 0; k < 3; ++k) {
        rgb[c][k] = cv::saturate_cast<uint8_t>(scale * in[c][k] +
                                               options.noise_sigma_dn * random.gaussian(1.0));
      }
    }
  }
  return frame;
}

cv::Mat ContactSheet(const std::vector<RenderedFrame>& frames, const std::string& title,
                     int width) {
  const int count = std::max<int>(1, static_cast<int>(frames.size()));
  const int tile_width = width / count;
  const int tile_height = frames.empty() ? 1
                                         : tile_width * frames[0].mono.rows / frames[0].mono.cols;
  const int header = 24;
  cv::Mat sheet(header + 2 * tile_height, tile_width * count, CV_8UC3, cv::Scalar(30, 30, 30));
  for (int i = 0; i < static_cast<int>(frames.size()); ++i) {
    cv::Mat image, depth_color;
    cv::cvtColor(frames[i].mono, image, cv::COLOR_GRAY2BGR);
    cv::resize(image, image, {tile_width, tile_height}, 0, 0, cv::INTER_AREA);
    image.copyTo(sheet(cv::Rect(i * tile_width, header, tile_width, tile_height)));
    // log10 depth from 1 m (blue) to 2 km (red); sky black.
    cv::Mat log_depth;
    cv::log(frames[i].depth, log_depth);
    log_depth = log_depth / std::log(10.0);
    cv::Mat scaled;
    log_depth.convertTo(scaled, CV_8U, 255.0 / std::log10(2000.0));
    cv::applyColorMap(scaled, depth_color, cv::COLORMAP_TURBO);
    depth_color.setTo(cv::Scalar(0, 0, 0), ~(frames[i].depth == frames[i].depth));
    cv::resize(depth_color, depth_color, {tile_width, tile_height}, 0, 0, cv::INTER_NEAREST);
    depth_color.copyTo(sheet(cv::Rect(i * tile_width, header + tile_height, tile_width, tile_height)));
  }
  cv::putText(sheet, title, {6, 17}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(255, 255, 255), 1,
              cv::LINE_AA);
  return sheet;
}

}  // namespace wide_baseline_stereo
