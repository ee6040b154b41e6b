#include "learning/detail/dream_kernels.h"

#include <algorithm>
#include <cmath>

namespace aibo::learning::detail {
namespace {

ShortTermMemory MakeMemory(const int* slots, int length) {
  ShortTermMemory m(length);
  for (int i = length - 1; i >= 0; --i) {
    if (slots[i] >= 0) m.Push(slots[i]);
  }
  return m;
}

// The RBF kernel of one sensor over its bins: K = G G^T for Gaussian features
// G[b][j] = exp(-(b - j)^2 / width^2) centred on every bin and cut at 2 widths,
// so K(b, b') falls off as a Gaussian of standard deviation `width` in b - b'.
// Being a Gram matrix, K (and any sum of such kernels) is positive definite,
// which keeps the batch passes convergent; a plain truncated Gaussian is not, and
// summed along several axes it makes the passes oscillate.
std::vector<double> SensorKernel(int radix, double width, int* reach) {
  const int r = std::max(1, static_cast<int>(std::ceil(2.0 * width)));
  std::vector<double> g(static_cast<size_t>(radix) * radix, 0.0);
  for (int b = 0; b < radix; ++b) {
    for (int j = std::max(0, b - r); j <= std::min(radix - 1, b + r); ++j) {
      g[b * radix + j] =
          std::exp(-static_cast<double>((b - j) * (b - j)) / (width * width));
    }
  }
  std::vector<double> k(static_cast<size_t>(radix) * radix, 0.0);
  for (int b = 0; b < radix; ++b) {
    for (int c = 0; c < radix; ++c) {
      double sum = 0;
      for (int j = 0; j < radix; ++j) sum += g[b * radix + j] * g[c * radix + j];
      k[b * radix + c] = sum;
    }
  }
  *reach = std::min(radix - 1, 2 * r);
  return k;
}

}  // namespace

// Builds, for every state, the visited states whose updates reach it and with
// what weight. The similarity of two states is a sum of kernels: the identity
// (a state is itself), one RBF kernel per blended sensor between states that
// differ only in that sensor's bin, and per fading slot j one between states
// whose memories differ only in slot j (weight fading_decay^(M - j) for a
// different action, 1 for the same). Weights are symmetric, so the sources of
// t are its neighbours among the visited states.
void BuildGeneralization(const DreamOptions& o, const std::vector<bool>& seen_actions,
                         Encoder* enc, Work* w) {
  const StateSpace& space = enc->space();
  const int ns = space.num_sensors();
  const int m = space.memory_length();
  std::vector<bool> gate(ns, false);
  std::vector<int> gate_of(ns, -1);
  for (int i = 0; i < ns; ++i) {
    if (const auto& mask = space.sensor(i).mask) {
      gate_of[i] = space.SensorIndex(mask->gate);
      gate[gate_of[i]] = true;
    }
  }
  std::vector<std::vector<double>> kernel(ns);
  std::vector<int> reach(ns, 0);
  if (o.rbf) {
    for (int i = 0; i < ns; ++i) {
      const Discretizer& d = space.sensor(i).discretizer;
      const double width = !d.continuous() || gate[i] ? 0.0
                           : o.rbf_width.empty()      ? 1.0
                                                      : o.rbf_width[i];
      if (width > 0 && d.radix() > 1)
        kernel[i] = SensorKernel(d.radix(), width, &reach[i]);
    }
  }
  std::vector<int> symbols{-1};
  for (int a = 0; a < static_cast<int>(seen_actions.size()); ++a) {
    if (seen_actions[a]) symbols.push_back(a);
  }
  const int fading_slots = o.fading_memory ? o.fading_slots : 0;

  struct Link {
    uint32_t target;
    Neighbour source;
  };
  std::vector<Link> links;
  std::vector<int> bins(ns);
  int slots[ShortTermMemory::kMaxLength];
  for (uint32_t s = 0; s < w->visited; ++s) {
    const int* own = &w->bins[static_cast<size_t>(s) * ns];
    const ShortTermMemory& memory = w->memories[s];
    double self = 1.0 + fading_slots;
    for (int i = 0; i < ns; ++i) {
      if (!kernel[i].empty())
        self += kernel[i][own[i] * (space.sensor(i).discretizer.radix() + 1)];
    }
    links.push_back(Link{s, Neighbour{s, static_cast<float>(self)}});
    for (int i = 0; i < ns; ++i) {
      if (kernel[i].empty()) continue;
      // A masked sensor reads its preset bin: it has no neighbours to blend with.
      if (gate_of[i] >= 0 && own[gate_of[i]] == space.sensor(i).mask->gate_bin) continue;
      const int radix = space.sensor(i).discretizer.radix();
      std::copy(own, own + ns, bins.begin());
      for (int b = std::max(0, own[i] - reach[i]);
           b <= std::min(radix - 1, own[i] + reach[i]); ++b) {
        if (b == own[i]) continue;
        bins[i] = b;
        links.push_back(
            Link{enc->Intern(bins, memory),
                 Neighbour{s, static_cast<float>(kernel[i][own[i] * radix + b])}});
      }
    }
    std::copy(own, own + ns, bins.begin());
    for (int j = m - fading_slots; j < m; ++j) {
      for (int k = 0; k < m; ++k) slots[k] = memory.at(k);
      const float weight = static_cast<float>(std::pow(o.fading_decay, m - j));
      for (int symbol : symbols) {
        if (symbol == memory.at(j)) continue;
        // Empty slots only ever sit at the old end of the memory.
        if (symbol < 0 && j + 1 < m && memory.at(j + 1) >= 0) continue;
        if (symbol >= 0 && j > 0 && memory.at(j - 1) < 0) continue;
        slots[j] = symbol;
        links.push_back(
            Link{enc->Intern(bins, MakeMemory(slots, m)), Neighbour{s, weight}});
      }
    }
  }
  // Counting sort by target keeps each target's sources in generation order.
  const size_t states = w->keys.size();
  w->in_begin.assign(states + 1, 0);
  for (const Link& l : links) ++w->in_begin[l.target + 1];
  for (size_t t = 0; t < states; ++t) w->in_begin[t + 1] += w->in_begin[t];
  w->in.resize(links.size());
  std::vector<uint32_t> fill(w->in_begin.begin(), w->in_begin.end() - 1);
  for (const Link& l : links) w->in[fill[l.target]++] = l.source;
}

}  // namespace aibo::learning::detail
