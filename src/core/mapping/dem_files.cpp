#include "wide_baseline_stereo/mapping/dem_files.h"

#include <gdal_priv.h>
#include <gdal_utils.h>
#include <ogr_spatialref.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

namespace wide_baseline_stereo {
namespace {

cv::Mat NorthUp(const TerrainMap& map, bool std_dev) {
  const int n = map.cells();
  cv::Mat image(n, n, CV_32F, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  for (int row = 0; row < n; ++row) {
    for (int column = 0; column < n; ++column) {
      const TerrainCell& cell = map.At(column, row);
      if (cell.known()) image.at<float>(n - 1 - row, column) = static_cast<float>(std_dev ? cell.height_std : cell.height);
    }
  }
  return image;
}

// The [2 %, 98 %] span of the finite values (both 0 where there are none).
void Span(const cv::Mat& image, double* low, double* high) {
  std::vector<float> values;
  for (int y = 0; y < image.rows; ++y) {
    for (int x = 0; x < image.cols; ++x) {
      if (std::isfinite(image.at<float>(y, x))) values.push_back(image.at<float>(y, x));
    }
  }
  *low = *high = 0;
  if (values.empty()) return;
  std::sort(values.begin(), values.end());
  *low = values[values.size() * 2 / 100];
  *high = values[std::min(values.size() - 1, values.size() * 98 / 100)];
}

struct GdalDatasetCloser {
  void operator()(GDALDataset* dataset) const { GDALClose(dataset); }
};

}  // namespace

cv::Mat HeightImage(const TerrainMap& map) { return NorthUp(map, false); }
cv::Mat HeightStdImage(const TerrainMap& map) { return NorthUp(map, true); }

cv::Mat HillshadeImage(const cv::Mat& height, double cell_size_m) {
  double low, high;
  Span(height, &low, &high);
  cv::Mat colour(height.size(), CV_8UC3, cv::Scalar(0, 0, 0));
  cv::Mat ramp(1, 256, CV_8UC1), turbo;  // the height tint, once
  for (int i = 0; i < 256; ++i) ramp.at<uchar>(0, i) = static_cast<uchar>(i);
  cv::applyColorMap(ramp, turbo, cv::COLORMAP_TURBO);
  const double azimuth = 315 * M_PI / 180, altitude = 45 * M_PI / 180;
  for (int y = 0; y < height.rows; ++y) {
    for (int x = 0; x < height.cols; ++x) {
      const float h = height.at<float>(y, x);
      if (!std::isfinite(h)) continue;
      auto at = [&](int yy, int xx) {
        yy = std::clamp(yy, 0, height.rows - 1);
        xx = std::clamp(xx, 0, height.cols - 1);
        const float v = height.at<float>(yy, xx);
        return std::isfinite(v) ? v : h;
      };
      // Image rows run south: d/dy (north) = -(down the rows).
      const double dzdx = (at(y, x + 1) - at(y, x - 1)) / (2 * cell_size_m);
      const double dzdy = -(at(y + 1, x) - at(y - 1, x)) / (2 * cell_size_m);
      const double slope = std::atan(std::hypot(dzdx, dzdy));
      const double aspect = std::atan2(-dzdx, -dzdy);  // direction the surface faces, from north
      const double shade = std::max(0.0, std::cos(altitude) * std::sin(slope) * std::cos(azimuth - aspect) +
                                             std::sin(altitude) * std::cos(slope));
      const double t = high > low ? std::clamp((h - low) / (high - low), 0.0, 1.0) : 0.5;
      const cv::Vec3b c = turbo.at<cv::Vec3b>(0, static_cast<int>(std::lround(255 * t)));
      const double light = 0.25 + 0.75 * shade;
      colour.at<cv::Vec3b>(y, x) = cv::Vec3b(cv::saturate_cast<uchar>(c[0] * light), cv::saturate_cast<uchar>(c[1] * light),
                                             cv::saturate_cast<uchar>(c[2] * light));
    }
  }
  return colour;
}

cv::Rect KnownBounds(const cv::Mat& height, int margin) {
  int left = height.cols, top = height.rows, right = -1, bottom = -1;
  for (int y = 0; y < height.rows; ++y) {
    for (int x = 0; x < height.cols; ++x) {
      if (!std::isfinite(height.at<float>(y, x))) continue;
      left = std::min(left, x);
      right = std::max(right, x);
      top = std::min(top, y);
      bottom = std::max(bottom, y);
    }
  }
  if (right < 0) return cv::Rect(0, 0, height.cols, height.rows);
  const cv::Rect known(left - margin, top - margin, right - left + 1 + 2 * margin, bottom - top + 1 + 2 * margin);
  return known & cv::Rect(0, 0, height.cols, height.rows);
}

cv::Mat StdImage(const cv::Mat& height_std, double max_std_m) {
  cv::Mat scaled(height_std.size(), CV_8UC1, cv::Scalar(0));
  for (int y = 0; y < height_std.rows; ++y) {
    for (int x = 0; x < height_std.cols; ++x) {
      const float s = height_std.at<float>(y, x);
      if (std::isfinite(s)) scaled.at<uchar>(y, x) = cv::saturate_cast<uchar>(255.0 * std::min(1.0, s / max_std_m));
    }
  }
  cv::Mat colour;
  cv::applyColorMap(scaled, colour, cv::COLORMAP_VIRIDIS);
  colour.setTo(cv::Scalar(0, 0, 0), ~(height_std == height_std));
  return colour;
}

std::string WriteGeoTiff(const std::string& path, const TerrainMap& map, const std::string& frame) {
  GDALAllRegister();
  GDALDriver* driver = GetGDALDriverManager()->GetDriverByName("GTiff");
  if (driver == nullptr) return "GDAL has no GTiff driver";
  const int n = map.cells();
  std::unique_ptr<GDALDataset, GdalDatasetCloser> dataset(driver->Create(path.c_str(), n, n, 2, GDT_Float32, nullptr));
  if (!dataset) return path + ": GDAL cannot create it";
  // The north-west corner: the window's min x, max y.
  const Eigen::Vector2d north_west = map.CellCentre(0, n - 1) + 0.5 * map.cell_size_m() * Eigen::Vector2d(-1, 1);
  double geotransform[6] = {north_west.x(), map.cell_size_m(), 0, north_west.y(), 0, -map.cell_size_m()};
  dataset->SetGeoTransform(geotransform);
  OGRSpatialReference local;
  local.SetLocalCS((frame + " (local, metres)").c_str());
  local.SetLinearUnits(SRS_UL_METER, 1.0);
  char* wkt = nullptr;
  local.exportToWkt(&wkt);
  dataset->SetProjection(wkt);
  CPLFree(wkt);
  const cv::Mat bands[2] = {HeightImage(map), HeightStdImage(map)};
  const char* names[2] = {"height_m", "height_std_m"};
  for (int b = 0; b < 2; ++b) {
    GDALRasterBand* band = dataset->GetRasterBand(b + 1);
    band->SetNoDataValue(std::numeric_limits<double>::quiet_NaN());
    band->SetDescription(names[b]);
    cv::Mat data = bands[b].clone();
    if (band->RasterIO(GF_Write, 0, 0, n, n, data.ptr<float>(), n, n, GDT_Float32, 0, 0) != CE_None) {
      return path + ": GDAL could not write band " + std::to_string(b + 1);
    }
  }
  return "";
}

std::string WriteDemFiles(const std::string& prefix, const TerrainMap& map, const std::string& frame) {
  const std::string written = WriteGeoTiff(prefix + ".tif", map, frame);
  if (!written.empty()) return written;
  const cv::Mat height = HeightImage(map);
  const cv::Rect known = KnownBounds(height);
  if (!cv::imwrite(prefix + ".png", HillshadeImage(height, map.cell_size_m())(known)) ||
      !cv::imwrite(prefix + "_std.png", StdImage(HeightStdImage(map), 1.0)(known))) {
    return "cannot write " + prefix + ".png or " + prefix + "_std.png";
  }
  return "";
}

std::string ReadGeoTiff(const std::string& path, cv::Mat* height, cv::Mat* height_std, double geotransform[6],
                        std::string* wkt) {
  GDALAllRegister();
  std::unique_ptr<GDALDataset, GdalDatasetCloser> dataset(static_cast<GDALDataset*>(GDALOpen(path.c_str(), GA_ReadOnly)));
  if (!dataset) return path + ": GDAL cannot open it";
  if (dataset->GetRasterCount() != 2) return path + ": " + std::to_string(dataset->GetRasterCount()) + " bands, not 2";
  const int w = dataset->GetRasterXSize(), h = dataset->GetRasterYSize();
  cv::Mat* out[2] = {height, height_std};
  for (int b = 0; b < 2; ++b) {
    out[b]->create(h, w, CV_32F);
    if (dataset->GetRasterBand(b + 1)->RasterIO(GF_Read, 0, 0, w, h, out[b]->ptr<float>(), w, h, GDT_Float32, 0, 0) !=
        CE_None) {
      return path + ": GDAL could not read band " + std::to_string(b + 1);
    }
  }
  dataset->GetGeoTransform(geotransform);
  const char* projection = dataset->GetProjectionRef();
  *wkt = projection != nullptr ? projection : "";
  return "";
}

std::string GdalInfoText(const std::string& path) {
  GDALAllRegister();
  std::unique_ptr<GDALDataset, GdalDatasetCloser> dataset(static_cast<GDALDataset*>(GDALOpen(path.c_str(), GA_ReadOnly)));
  if (!dataset) return "";
  char* text = GDALInfo(GDALDataset::ToHandle(dataset.get()), nullptr);
  const std::string info = text != nullptr ? text : "";
  CPLFree(text);
  return info;
}

}  // namespace wide_baseline_stereo
