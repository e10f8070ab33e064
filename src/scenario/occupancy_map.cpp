// OccupancyMap methods and the map_server YAML + image loader.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "dln/scenario/scenario.hpp"
#include "yaml_fields.hpp"

namespace dln::scenario {

namespace fs = std::filesystem;
using detail::fail;

bool OccupancyMap::worldToCell(double x, double y, int* col, int* row) const {
  if (!(resolution > 0.0) || !std::isfinite(x) || !std::isfinite(y)) return false;
  const double fc = std::floor((x - origin_x) / resolution);
  const double fr = std::floor((y - origin_y) / resolution);
  if (!(fc >= 0.0 && fr >= 0.0 && fc < width && fr < height)) return false;
  if (col) *col = static_cast<int>(fc);
  if (row) *row = static_cast<int>(fr);
  return true;
}

Point2D OccupancyMap::cellCenter(int col, int row) const {
  return Point2D{origin_x + (col + 0.5) * resolution, origin_y + (row + 0.5) * resolution};
}

bool OccupancyMap::containsWorld(double x, double y) const {
  return worldToCell(x, y, nullptr, nullptr);
}

bool OccupancyMap::blockedWorld(double x, double y) const {
  int c = 0;
  int r = 0;
  if (!worldToCell(x, y, &c, &r)) return true;
  return at(c, r) != kFree;
}

namespace detail {
std::string readTextFile(const std::string& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) fail(path, "file", "is a directory, not a YAML file");
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, "file", "cannot open for reading");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) fail(path, "file", "read error");
  return ss.str();
}
}  // namespace detail

namespace {

// The map's image, 8 bits per channel, grey, RGB or RGBA; ScenarioError(file, "image") else.
cv::Mat readMapImage(const std::string& file, const std::string& image_path) {
  cv::Mat img;
  try {
    img = cv::imread(image_path, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    fail(file, "image", "cannot decode " + image_path + ": " + e.what());
  }
  if (img.empty()) fail(file, "image", "cannot decode image " + image_path);
  if (img.depth() != CV_8U) {
    fail(file, "image", "unsupported pixel depth in " + image_path + " (need 8 bits per channel)");
  }
  const int channels = img.channels();
  if (channels != 1 && channels != 3 && channels != 4) {
    fail(file, "image", "unsupported channel count " + std::to_string(channels) + " in " + image_path);
  }
  return img;
}

// map_server's trinary mode: a pixel's occupancy probability (its mean colour, negated or
// not) above occ_th is occupied, below free_th free, else unknown; image row 0 is the top.
void rasterize(const cv::Mat& img, bool negate, double occ_th, double free_th, OccupancyMap& map) {
  const int channels = img.channels();
  map.width = img.cols;
  map.height = img.rows;
  map.data.assign(static_cast<size_t>(map.width) * map.height, OccupancyMap::kUnknown);
  const int colour_channels = channels == 1 ? 1 : 3;  // alpha is ignored (trinary mode)
  for (int img_row = 0; img_row < img.rows; ++img_row) {
    const uint8_t* px = img.ptr<uint8_t>(img_row);
    const int row = map.height - 1 - img_row;  // image top = highest y
    for (int col = 0; col < img.cols; ++col) {
      int sum = 0;
      for (int ch = 0; ch < colour_channels; ++ch) sum += px[col * channels + ch];
      const double value = static_cast<double>(sum) / colour_channels;
      const double p = negate ? value / 255.0 : (255.0 - value) / 255.0;
      int8_t cell = OccupancyMap::kUnknown;
      if (p > occ_th) {
        cell = OccupancyMap::kOccupied;
      } else if (p < free_th) {
        cell = OccupancyMap::kFree;
      }
      map.data[static_cast<size_t>(row) * map.width + col] = cell;
    }
  }
}

}  // namespace

OccupancyMap loadMap(const std::string& yaml_path) {
  const std::string& file = yaml_path;
  const YAML::Node root = detail::parseYaml(detail::readTextFile(yaml_path), file);
  const detail::Fields f(root, file, "",
                         {"image", "resolution", "origin", "negate", "occupied_thresh",
                          "free_thresh", "mode"});

  OccupancyMap map;
  map.yaml_path = yaml_path;

  if (f.has("mode")) {
    const std::string mode = detail::readString(f.get("mode"), file, "mode");
    if (mode != "trinary") {
      fail(file, "mode", "unsupported mode '" + mode + "' (only 'trinary' is supported)");
    }
  }

  map.resolution = detail::readDouble(f.required("resolution"), file, "resolution");
  if (!(map.resolution > 0.0)) fail(file, "resolution", "must be > 0 m per cell");

  const auto origin =
      detail::readNumbers(f.required("origin"), file, "origin", 3, "[x, y, yaw]");
  map.origin_x = origin[0];
  map.origin_y = origin[1];
  map.origin_yaw = origin[2];
  if (map.origin_yaw != 0.0) {
    fail(file, "origin",
         "yaw must be 0 (rotated maps are not supported), got " + detail::formatDouble(origin[2]));
  }

  bool negate = false;
  if (f.has("negate")) {
    const YAML::Node& n = f.get("negate");
    if (n.IsScalar() && (n.Scalar() == "0" || n.Scalar() == "1") && n.Tag() != "!") {
      negate = n.Scalar() == "1";
    } else {
      negate = detail::readBool(n, file, "negate");
    }
  }

  const double occ_th = detail::readDouble(f.required("occupied_thresh"), file, "occupied_thresh");
  const double free_th = detail::readDouble(f.required("free_thresh"), file, "free_thresh");
  if (occ_th < 0.0 || occ_th > 1.0) fail(file, "occupied_thresh", "must be in [0, 1]");
  if (free_th < 0.0 || free_th > 1.0) fail(file, "free_thresh", "must be in [0, 1]");
  if (free_th > occ_th) fail(file, "free_thresh", "must not be greater than occupied_thresh");

  const std::string image = detail::readString(f.required("image"), file, "image");
  if (image.empty()) fail(file, "image", "must not be empty");
  fs::path image_path(image);
  if (image_path.is_relative()) image_path = fs::path(yaml_path).parent_path() / image_path;
  image_path = image_path.lexically_normal();
  map.image_path = image_path.string();
  std::error_code ec;
  if (!fs::is_regular_file(image_path, ec)) {
    fail(file, "image", "image file not found: " + map.image_path);
  }

  rasterize(readMapImage(file, map.image_path), negate, occ_th, free_th, map);
  return map;
}

}  // namespace dln::scenario
