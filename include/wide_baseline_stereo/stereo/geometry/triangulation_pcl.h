#pragma once
// The PCL point type of triangulated clouds. Include only where a PCL cloud is needed: PCL
// headers are heavy.

#include "wide_baseline_stereo/stereo/geometry/triangulation.h"

#define PCL_NO_PRECOMPILE
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

namespace wide_baseline_stereo {

struct EIGEN_ALIGN16 PointXYZIRangeSigma {
  PCL_ADD_POINT4D;
  float intensity;
  float range_sigma;
  float range_sigma_matching;
  PCL_MAKE_ALIGNED_OPERATOR_NEW
};

pcl::PointCloud<PointXYZIRangeSigma> ToPointCloud(const std::vector<TriangulatedPoint>& points);

}  // namespace wide_baseline_stereo

POINT_CLOUD_REGISTER_POINT_STRUCT(wide_baseline_stereo::PointXYZIRangeSigma,
                                  (float, x, x)(float, y, y)(float, z, z)(float, intensity,
                                                                          intensity)(
                                      float, range_sigma, range_sigma)(float, range_sigma_matching,
                                                                       range_sigma_matching))
