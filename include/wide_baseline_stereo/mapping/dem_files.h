#pragma once
// The terrain map as files that tools read: a GeoTIFF (through GDAL) with the height in band 1 and
// its sigma in band 2, NaN where unknown, georeferenced in the odometry frame's metres under a
// local coordinate system; and PNGs for people: a hillshade coloured by height, and the sigma.

#include "wide_baseline_stereo/mapping/terrain_map.h"

#include <opencv2/core.hpp>

#include <string>

namespace wide_baseline_stereo {

/// The map as north-up images (row 0 = the largest y), CV_32F, NaN where unknown.
cv::Mat HeightImage(const TerrainMap& map);
cv::Mat HeightStdImage(const TerrainMap& map);

/// Hillshade (sun from the north-west, 45 deg up) tinted by height over its 2-98 % span, CV_8UC3
/// (BGR), black where unknown; and sigma on a colour scale over [0, max_std_m], black unknown.
cv::Mat HillshadeImage(const cv::Mat& height, double cell_size_m);
cv::Mat StdImage(const cv::Mat& height_std, double max_std_m);

/// The smallest rectangle holding every known (finite) cell of a north-up image, with `margin`
/// cells around it where the image allows; the whole image where none is known. The PNGs are
/// cropped to it, the GeoTIFF keeps the whole window.
cv::Rect KnownBounds(const cv::Mat& height, int margin = 2);

/// Writes `path` (.tif): 2 Float32 bands, the geotransform of the map's north-west corner and
/// cell size, the local coordinate system `frame` (metres). "" or why not.
std::string WriteGeoTiff(const std::string& path, const TerrainMap& map, const std::string& frame);

/// All three files of the map: `prefix`.tif (WriteGeoTiff), `prefix`.png (the hillshade) and
/// `prefix`_std.png (sigma over 0-1 m), the pictures cropped to KnownBounds. "" or why not.
std::string WriteDemFiles(const std::string& prefix, const TerrainMap& map, const std::string& frame);

/// Reads a GeoTIFF that WriteGeoTiff wrote: its two bands, the geotransform (6 numbers) and the
/// coordinate system's WKT. "" or why not.
std::string ReadGeoTiff(const std::string& path, cv::Mat* height, cv::Mat* height_std, double geotransform[6],
                        std::string* wkt);

/// What `gdalinfo path` prints (GDAL's own GDALInfo, the library behind the command), or "" where
/// GDAL cannot open the file.
std::string GdalInfoText(const std::string& path);

}  // namespace wide_baseline_stereo
