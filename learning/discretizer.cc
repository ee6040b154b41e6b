#include "learning/discretizer.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace aibo::learning {
namespace {

Status CheckRange(double min, double max) {
  if (!std::isfinite(min) || !std::isfinite(max) || !(min < max)) {
    std::ostringstream m;
    m << "range [" << min << ", " << max << "] is empty or not finite (need min < max)";
    return InvalidArgumentError(m.str());
  }
  return Status::Ok();
}

}  // namespace

StatusOr<Discretizer> Discretizer::EqualWidth(double min, double max, int bins) {
  AIBO_RETURN_IF_ERROR(CheckRange(min, max));
  if (bins < 1 || bins > 1 << 16) {
    return InvalidArgumentError("bins must be in 1..65536, got " + std::to_string(bins));
  }
  Discretizer d;
  d.kind_ = Kind::kEqualWidth;
  d.min_ = min;
  d.max_ = max;
  d.radix_ = bins;
  d.scale_ = bins / (max - min);
  return d;
}

StatusOr<Discretizer> Discretizer::Edges(double min, double max,
                                         std::vector<double> edges) {
  AIBO_RETURN_IF_ERROR(CheckRange(min, max));
  double previous = min;
  for (double e : edges) {
    if (!std::isfinite(e) || e <= previous || e > max) {
      std::ostringstream m;
      m << "edge " << e << " must be finite, above " << previous << " and at most "
        << max;
      return InvalidArgumentError(m.str());
    }
    previous = e;
  }
  Discretizer d;
  d.kind_ = Kind::kEdges;
  d.min_ = min;
  d.max_ = max;
  d.radix_ = static_cast<int>(edges.size()) + 1;
  d.edges_ = std::move(edges);
  return d;
}

StatusOr<Discretizer> Discretizer::Logarithmic(double min, double max, int bins) {
  AIBO_RETURN_IF_ERROR(CheckRange(min, max));
  if (bins < 1 || bins > 1 << 16) {
    return InvalidArgumentError("bins must be in 1..65536, got " + std::to_string(bins));
  }
  Discretizer d;
  d.kind_ = Kind::kLogarithmic;
  d.min_ = min;
  d.max_ = max;
  d.radix_ = bins;
  d.scale_ = bins / std::log1p(max - min);
  return d;
}

StatusOr<Discretizer> Discretizer::Quantile(std::span<const double> samples, double min,
                                            double max, int bins) {
  AIBO_RETURN_IF_ERROR(CheckRange(min, max));
  if (bins < 1 || bins > 1 << 16) {
    return InvalidArgumentError("bins must be in 1..65536, got " + std::to_string(bins));
  }
  if (samples.empty()) return InvalidArgumentError("quantile discretizer needs samples");
  std::vector<double> sorted;
  sorted.reserve(samples.size());
  for (double v : samples) {
    if (std::isnan(v)) return InvalidArgumentError("quantile sample is NaN");
    sorted.push_back(std::clamp(v, min, max));
  }
  std::sort(sorted.begin(), sorted.end());
  std::vector<double> edges;
  for (int i = 1; i < bins; ++i) {
    const size_t at = std::min(sorted.size() - 1, sorted.size() * i / bins);
    const double e = sorted[at];
    if (e > min && (edges.empty() || e > edges.back())) edges.push_back(e);
  }
  AIBO_ASSIGN_OR_RETURN(Discretizer d, Edges(min, max, std::move(edges)));
  d.kind_ = Kind::kQuantile;
  return d;
}

StatusOr<Discretizer> Discretizer::ValueMap(std::vector<std::pair<int, int>> map,
                                            int default_class, int classes) {
  if (classes < 1 || classes > 1 << 16) {
    return InvalidArgumentError("classes must be in 1..65536, got " +
                                std::to_string(classes));
  }
  if (default_class < 0 || default_class >= classes) {
    return InvalidArgumentError("default class " + std::to_string(default_class) +
                                " is outside 0.." + std::to_string(classes - 1));
  }
  std::sort(map.begin(), map.end());
  for (size_t i = 0; i < map.size(); ++i) {
    if (map[i].second < 0 || map[i].second >= classes) {
      return InvalidArgumentError("value " + std::to_string(map[i].first) +
                                  " maps to class " + std::to_string(map[i].second) +
                                  ", outside 0.." + std::to_string(classes - 1));
    }
    if (i > 0 && map[i].first == map[i - 1].first) {
      return InvalidArgumentError("value " + std::to_string(map[i].first) +
                                  " is mapped twice");
    }
  }
  Discretizer d;
  d.kind_ = Kind::kValueMap;
  d.radix_ = classes;
  d.map_ = std::move(map);
  d.default_class_ = default_class;
  d.min_ = d.map_.empty() ? 0 : d.map_.front().first;
  d.max_ = d.map_.empty() ? 0 : d.map_.back().first;
  return d;
}

StatusOr<Discretizer> Discretizer::Integer(int min, int max) {
  if (min > max || static_cast<int64_t>(max) - min >= (1 << 16)) {
    return InvalidArgumentError("integer range [" + std::to_string(min) + ", " +
                                std::to_string(max) +
                                "] must be non-empty and < 65536 wide");
  }
  Discretizer d;
  d.kind_ = Kind::kInteger;
  d.min_ = min;
  d.max_ = max;
  d.radix_ = max - min + 1;
  return d;
}

int Discretizer::Bin(double value, bool* clamped) const {
  if (kind_ == Kind::kValueMap) {
    *clamped = false;
    const int v = static_cast<int>(std::lround(value));
    auto it =
        std::lower_bound(map_.begin(), map_.end(), std::pair<int, int>(v, -1 << 30));
    if (it != map_.end() && it->first == v && static_cast<double>(v) == value)
      return it->second;
    return default_class_;
  }
  *clamped = value < min_ || value > max_;
  const double v = std::clamp(value, min_, max_);
  int bin = 0;
  switch (kind_) {
    case Kind::kEqualWidth:
      bin = static_cast<int>((v - min_) * scale_);
      break;
    case Kind::kLogarithmic:
      bin = static_cast<int>(std::log1p(v - min_) * scale_);
      break;
    case Kind::kEdges:
    case Kind::kQuantile:
      bin = static_cast<int>(std::upper_bound(edges_.begin(), edges_.end(), v) -
                             edges_.begin());
      break;
    case Kind::kInteger:
      bin = static_cast<int>(std::lround(v - min_));
      break;
    case Kind::kValueMap:
      break;
  }
  return std::min(bin, radix_ - 1);
}

double Discretizer::BinCentre(int bin) const {
  bin = std::clamp(bin, 0, radix_ - 1);
  switch (kind_) {
    case Kind::kEqualWidth:
      return min_ + (bin + 0.5) / scale_;
    case Kind::kLogarithmic:
      return min_ + std::expm1((bin + 0.5) / scale_);
    case Kind::kEdges:
    case Kind::kQuantile: {
      const double lo = bin == 0 ? min_ : edges_[bin - 1];
      const double hi = bin == radix_ - 1 ? max_ : edges_[bin];
      return (lo + hi) / 2;
    }
    case Kind::kInteger:
      return min_ + bin;
    case Kind::kValueMap:
      for (const auto& [value, cls] : map_) {
        if (cls == bin) return value;
      }
      return bin;
  }
  return bin;
}

std::string Discretizer::Describe() const {
  std::ostringstream out;
  switch (kind_) {
    case Kind::kEqualWidth:
      out << "equal_width(" << min_ << ".." << max_ << ", " << radix_ << " bins)";
      break;
    case Kind::kLogarithmic:
      out << "log(" << min_ << ".." << max_ << ", " << radix_ << " bins)";
      break;
    case Kind::kEdges:
    case Kind::kQuantile:
      out << (kind_ == Kind::kEdges ? "edges(" : "quantile(") << min_;
      for (double e : edges_) out << " | " << e;
      out << " .. " << max_ << ")";
      break;
    case Kind::kValueMap:
      out << "map(";
      for (const auto& [value, cls] : map_) out << value << "->" << cls << " ";
      out << "else " << default_class_ << ")";
      break;
    case Kind::kInteger:
      out << "integer(" << min_ << ".." << max_ << ")";
      break;
  }
  return out.str();
}

}  // namespace aibo::learning
