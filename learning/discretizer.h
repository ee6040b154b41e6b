// Discretizers turn one raw sensor value into a bin (thesis section 3.3.3).
//
// Kinds: equal-width bins; explicit edges (the thesis's tables); logarithmic
// (finer close up, as section 5.2.6 proposes for distance); quantile edges
// computed from recorded values; a value map (Voice ID 37 -> 1, else 0); and an
// integer identity for small discrete ranges (Pink_Ball 0-1). Values outside the
// configured range clamp to the nearest bin and say so. A Discretizer is an
// immutable value; safe to share between threads.
#ifndef AIBO_LEARNING_DISCRETIZER_H_
#define AIBO_LEARNING_DISCRETIZER_H_

#include <span>
#include <string>
#include <utility>
#include <vector>

#include "common/status.h"

namespace aibo::learning {

class Discretizer {
 public:
  enum class Kind { kEqualWidth, kEdges, kLogarithmic, kQuantile, kValueMap, kInteger };

  // `bins` equal bins over [min, max]. INVALID_ARGUMENT unless min < max, bins >= 1.
  static StatusOr<Discretizer> EqualWidth(double min, double max, int bins);
  // Bin i covers [edges[i-1], edges[i]) with bin 0 starting at min and the last
  // bin ending at max (inclusive). `edges` are the lower bounds of bins 1..n-1:
  // the thesis's Distance 100-299 / 300-499 / 500-699 / 700-900 is
  // Edges(100, 900, {300, 500, 700}). Edges must increase strictly inside (min, max].
  static StatusOr<Discretizer> Edges(double min, double max, std::vector<double> edges);
  // Bins of equal width in log(1 + v - min): narrow near min, wide near max.
  static StatusOr<Discretizer> Logarithmic(double min, double max, int bins);
  // Edges at the 1/bins, 2/bins, ... quantiles of `samples` (values outside
  // [min, max] are clamped first); repeated edges are merged, so fewer bins may
  // result. INVALID_ARGUMENT on no samples or a NaN sample.
  static StatusOr<Discretizer> Quantile(std::span<const double> samples, double min,
                                        double max, int bins);
  // Exact integer values map to classes; everything else is `default_class`.
  // Classes are 0..classes-1.
  static StatusOr<Discretizer> ValueMap(std::vector<std::pair<int, int>> map,
                                        int default_class, int classes);
  // One bin per integer in [min, max]; values are rounded to the nearest integer.
  static StatusOr<Discretizer> Integer(int min, int max);

  Kind kind() const { return kind_; }
  // Number of bins (the sensor's radix in the state key).
  int radix() const { return radix_; }
  double min() const { return min_; }
  double max() const { return max_; }
  // Lower bounds of bins 1..radix-1 for the edge-based kinds (empty otherwise).
  const std::vector<double>& edges() const { return edges_; }
  const std::vector<std::pair<int, int>>& value_map() const { return map_; }
  int default_class() const { return default_class_; }
  // True for kinds that order their bins along a continuous axis, so that
  // neighbouring bins are similar (RBF generalization blends only these).
  bool continuous() const { return kind_ != Kind::kValueMap && kind_ != Kind::kInteger; }

  // The bin of `value`. Sets *clamped when value lay outside [min, max].
  // REQUIRES: value is not NaN (StateSpace checks and names the sensor).
  int Bin(double value, bool* clamped) const;
  // A representative raw value of `bin` (its centre), for display and RBF.
  double BinCentre(int bin) const;

  std::string Describe() const;

  friend bool operator==(const Discretizer& a, const Discretizer& b) {
    return a.kind_ == b.kind_ && a.min_ == b.min_ && a.max_ == b.max_ &&
           a.radix_ == b.radix_ && a.edges_ == b.edges_ && a.map_ == b.map_ &&
           a.default_class_ == b.default_class_;
  }

 private:
  Discretizer() = default;

  Kind kind_ = Kind::kEqualWidth;
  double min_ = 0;
  double max_ = 1;
  int radix_ = 1;
  double scale_ = 1;  // bins per unit (equal width) or per log unit
  std::vector<double> edges_;
  std::vector<std::pair<int, int>> map_;
  int default_class_ = 0;
};

}  // namespace aibo::learning

#endif  // AIBO_LEARNING_DISCRETIZER_H_
