// dense(), the product every layer runs, against a plain double-precision loop on shapes that
// reach every kernel path: the small-n blocks and their tails, the large-n panels with a masked
// last vector, several panel depths, and output counts that end inside a register block.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "model/runtime/native_layers.h"

namespace motion {
namespace {

Dense random_layer(int out, int in, std::mt19937& rng) {
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  Dense d;
  d.out = out;
  d.in = in;
  d.weight.resize(static_cast<size_t>(out) * in);
  d.bias.resize(out);
  for (float& w : d.weight) w = u(rng);
  for (float& b : d.bias) b = u(rng);
  prepare_dense(d);
  return d;
}

TEST(NativeLayers, DenseEqualsAPlainProductOnEveryPath) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (int out : {1, 6, 13, 16, 40, 64, 100, 200}) {
    for (int in : {1, 5, 36, 129, 300}) {
      const Dense d = random_layer(out, in, rng);
      for (int n : {1, 2, 3, 7, 17, 63, 64, 65, 96, 113, 200}) {
        std::vector<float> x(static_cast<size_t>(in) * n), y(static_cast<size_t>(out) * n + 1, 42.0f);
        for (float& v : x) v = u(rng);
        dense(d, x.data(), n, y.data());
        double worst = 0;
        for (int o = 0; o < out; ++o)
          for (int j = 0; j < n; ++j) {
            double want = d.bias[o], size = std::abs(d.bias[o]);
            for (int i = 0; i < in; ++i) {
              want += static_cast<double>(d.weight[o * in + i]) * x[i * n + j];
              size += std::abs(static_cast<double>(d.weight[o * in + i]) * x[i * n + j]);
            }
            // Float rounding grows with the terms' sizes, not with the (cancelling) sum's.
            worst = std::max(worst, std::abs(y[o * n + j] - want) / size);
          }
        EXPECT_LE(worst, 1e-6) << out << "x" << in << " on " << n << " columns";
        EXPECT_EQ(y.back(), 42.0f) << "wrote past the output, " << out << "x" << in << " n " << n;
      }
    }
  }
}

// conv3() against the convolution written out: k=3, padding 1, stride 1 and 2, over batches whose
// columns end inside a panel, cross panels between samples, and stay under the small-n limit;
// also stride 1 at only the first positions (the decoder's last block, cropped to the pose).
TEST(NativeLayers, Conv3EqualsAPlainConvolution) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (auto [stride, crop] : {std::pair{1, 0}, std::pair{2, 0}, std::pair{1, 3}}) {
    for (auto [channels, out] : {std::pair{4, 13}, std::pair{48, 32}, std::pair{50, 8}}) {
      const Dense d = random_layer(out, 3 * channels, rng);
      for (int batch : {1, 3, 16}) {
        for (int length : {2, 5, 9, 23, 44, 65}) {
          const int out_length = stride == 1 ? std::max(1, length - crop) : (length - 1) / 2 + 1;
          const int n = batch * out_length;
          std::vector<float> x(static_cast<size_t>(channels) * batch * length), col(3 * x.size());
          std::vector<float> y(static_cast<size_t>(out) * n + 1, 42.0f);
          for (float& v : x) v = u(rng);
          conv3(d, x.data(), batch, length, stride, out_length, col.data(), y.data());
          double worst = 0;
          for (int o = 0; o < out; ++o)
            for (int b = 0; b < batch; ++b)
              for (int l = 0; l < out_length; ++l) {
                double want = d.bias[o], size = std::abs(d.bias[o]);
                for (int c = 0; c < channels; ++c)
                  for (int k = 0; k < 3; ++k) {
                    const int from = l * stride + k - 1;
                    if (from < 0 || from >= length) continue;
                    const double term = static_cast<double>(d.weight[(o * channels + c) * 3 + k]) *
                                        x[(static_cast<size_t>(c) * batch + b) * length + from];
                    want += term;
                    size += std::abs(term);
                  }
                worst = std::max(worst, std::abs(y[o * n + b * out_length + l] - want) / size);
              }
          EXPECT_LE(worst, 1e-6) << "stride " << stride << ", crop " << crop << ", " << channels << " -> " << out
                                 << " channels, batch " << batch << ", length " << length;
          EXPECT_EQ(y.back(), 42.0f);
        }
      }
    }
  }
}

// adaptive_norm() (equation 7) against the formula in double, on rows shorter than a vector (a
// row per lane), longer ones (vectors along the row) and row counts that leave a remainder, with
// and without the style's mu and sigma.
TEST(NativeLayers, AdaptiveNormEqualsTheFormula) {
  std::mt19937 rng(13);
  std::uniform_real_distribution<float> u(-2.0f, 2.0f);
  for (auto [channels, batch] : {std::pair{3, 1}, std::pair{16, 1}, std::pair{32, 3}, std::pair{5, 7}}) {
    for (int length : {2, 3, 5, 9, 15, 16, 17, 33}) {
      for (bool styled : {false, true}) {
        const size_t rows = static_cast<size_t>(channels) * batch;
        std::vector<float> h(rows * length + 1, 42.0f), gamma(channels), beta(channels), mu(rows), sigma(rows);
        for (size_t i = 0; i + 1 < h.size(); ++i) h[i] = u(rng) + (i % 3 == 0 ? 5.0f : 0.0f);
        for (float* v : {gamma.data(), beta.data()})
          for (int c = 0; c < channels; ++c) v[c] = u(rng);
        for (size_t r = 0; r < rows; ++r) mu[r] = u(rng), sigma[r] = u(rng);
        const std::vector<float> x = h;
        adaptive_norm(h.data(), channels, batch, length, gamma.data(), beta.data(), styled ? mu.data() : nullptr,
                      styled ? sigma.data() : nullptr);
        double worst = 0;
        for (size_t r = 0; r < rows; ++r) {
          const int c = static_cast<int>(r / batch);
          double mean = 0, var = 0;
          for (int l = 0; l < length; ++l) mean += x[r * length + l] / length;
          for (int l = 0; l < length; ++l) var += (x[r * length + l] - mean) * (x[r * length + l] - mean) / length;
          for (int l = 0; l < length; ++l) {
            const double norm = (x[r * length + l] - mean) / (std::sqrt(var) + 1e-5) * gamma[c] + beta[c];
            const double want = styled ? sigma[r] * norm + mu[r] : norm;
            worst = std::max(worst, std::abs(h[r * length + l] - want) / (std::abs(want) + 1.0));
          }
        }
        EXPECT_LE(worst, 2e-6) << channels << " channels, batch " << batch << ", length " << length
                               << (styled ? ", styled" : "");
        EXPECT_EQ(h.back(), 42.0f) << "wrote past the rows";
      }
    }
  }
}

// transpose_conv3_gather_leaky() against ConvTranspose1d's definition (k=3, stride 2, padding 1:
// input position l adds tap k to output 2l - 1 + k), then LeakyReLU, on rows shorter and longer
// than a vector.
TEST(NativeLayers, TransposedConvolutionEqualsItsDefinition) {
  std::mt19937 rng(17);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (int out : {3, 20})
    for (int batch : {1, 3})
      for (int length : {2, 5, 16, 17, 33, 40}) {
        const size_t n = static_cast<size_t>(batch) * length;
        const int out_length = 2 * length - 1;
        std::vector<float> t(3 * out * n), bias(out), y(static_cast<size_t>(out) * batch * out_length + 1, 42.0f);
        for (float& v : t) v = u(rng);
        for (float& v : bias) v = u(rng);
        transpose_conv3_gather_leaky(t.data(), out, batch, length, bias.data(), y.data());
        double worst = 0;
        for (int o = 0; o < out; ++o)
          for (int b = 0; b < batch; ++b)
            for (int j = 0; j < out_length; ++j) {
              double want = bias[o];
              for (int k = 0; k < 3; ++k)
                for (int l = 0; l < length; ++l)
                  if (2 * l - 1 + k == j) want += t[(static_cast<size_t>(k) * out + o) * n + b * length + l];
              want = want > 0 ? want : 0.2 * want;
              worst = std::max(worst, std::abs(y[(static_cast<size_t>(o) * batch + b) * out_length + j] - want));
            }
        EXPECT_LE(worst, 1e-6) << out << " channels, batch " << batch << ", length " << length;
        EXPECT_EQ(y.back(), 42.0f) << "wrote past the output";
      }
}

// soft_bound() against bound * std::tanh(x / bound) over the range a style input spans and far
// beyond it (where tanh is +-1), both signs, zero and a length that ends inside a vector.
TEST(NativeLayers, SoftBoundEqualsTanh) {
  const float bound = 3.0f;
  std::vector<float> x;
  for (float v = -60.0f; v <= 60.0f; v += 0.0037f) x.push_back(v);
  for (float v : {0.0f, -0.0f, 1e-30f, -1e-7f, 1.875f, -1.875f, 1e4f, -1e4f}) x.push_back(v);
  std::vector<float> y = x;
  soft_bound(y.data(), static_cast<int>(y.size()), bound);
  double worst = 0;
  for (size_t i = 0; i < x.size(); ++i) {
    const double want = bound * std::tanh(static_cast<double>(x[i]) / bound);
    worst = std::max(worst, std::abs(y[i] - want) / std::max(std::abs(want), 1e-30));
  }
  EXPECT_LE(worst, 4e-7) << "relative to bound * tanh(x / bound) in double";
  EXPECT_EQ(y[x.size() - 8], 0.0f);
}

}  // namespace
}  // namespace motion
