#include "conv_kernel.hpp"

#include <cmath>
#include <stdexcept>

namespace r2d::gp {

ConvParams::ConvParams(int q, int r, int d)
    : Q(q),
      R(r),
      D(d),
      S(static_cast<size_t>(q) * r, 1.0),
      log_len(static_cast<size_t>(q) * r * d, 0.0),
      log_lat(static_cast<size_t>(r) * d, 0.0),
      log_noise(q, std::log(0.1)) {}

std::vector<double> ConvParams::to_vector() const {
  std::vector<double> v;
  v.reserve(size());
  v.insert(v.end(), S.begin(), S.end());
  v.insert(v.end(), log_len.begin(), log_len.end());
  v.insert(v.end(), log_lat.begin(), log_lat.end());
  v.insert(v.end(), log_noise.begin(), log_noise.end());
  return v;
}

void ConvParams::from_vector(const std::vector<double>& v) {
  if (static_cast<int>(v.size()) != size()) throw std::invalid_argument("ConvParams: wrong size");
  auto it = v.begin();
  S.assign(it, it + Q * R);
  it += Q * R;
  log_len.assign(it, it + Q * R * D);
  it += Q * R * D;
  log_lat.assign(it, it + R * D);
  it += R * D;
  log_noise.assign(it, it + Q);
}

double ConvParams::len2(int q, int r, int d) const {
  return std::exp(2 * log_len[(static_cast<size_t>(q) * R + r) * D + d]);
}
double ConvParams::lat2(int r, int d) const {
  return std::exp(2 * log_lat[static_cast<size_t>(r) * D + d]);
}

double gauss_diag(const double* tau, const double* v, int D) {
  double e = 0, lc = 0;
  for (int d = 0; d < D; ++d) {
    e += tau[d] * tau[d] / v[d];
    lc += std::log(2 * M_PI * v[d]);
  }
  return std::exp(-0.5 * (e + lc));
}

void GaussDiag::set(const std::vector<double>& var) {
  v = var;
  iv.resize(v.size());
  logc = 0;
  for (size_t d = 0; d < v.size(); ++d) {
    iv[d] = 1.0 / v[d];
    logc -= 0.5 * std::log(2 * M_PI * v[d]);
  }
}

double GaussDiag::at(const double* a, const double* b) const {
  double e = 0;
  for (size_t d = 0; d < v.size(); ++d) {
    const double t = a[d] - b[d];
    e += t * t * iv[d];
  }
  return std::exp(logc - 0.5 * e);
}

std::vector<double> var_fu(const ConvParams& p, int q, int r) {
  std::vector<double> v(p.D);
  for (int d = 0; d < p.D; ++d) v[d] = p.len2(q, r, d) + p.lat2(r, d);
  return v;
}
std::vector<double> var_ff(const ConvParams& p, int q, int s, int r) {
  std::vector<double> v(p.D);
  for (int d = 0; d < p.D; ++d) v[d] = p.len2(q, r, d) + p.len2(s, r, d) + p.lat2(r, d);
  return v;
}
std::vector<double> var_uu(const ConvParams& p, int r) {
  std::vector<double> v(p.D);
  for (int d = 0; d < p.D; ++d) v[d] = p.lat2(r, d);
  return v;
}

double kff(const ConvParams& p, int q, int s, const double* x, const double* x2) {
  double k = 0;
  GaussDiag g;
  for (int r = 0; r < p.R; ++r) {
    g.set(var_ff(p, q, s, r));
    k += p.S[q * p.R + r] * p.S[s * p.R + r] * g.at(x, x2);
  }
  return k;
}

double kfu(const ConvParams& p, int q, int r, const double* x, const double* z) {
  GaussDiag g;
  g.set(var_fu(p, q, r));
  return p.S[q * p.R + r] * g.at(x, z);
}

double kuu(const ConvParams& p, int r, const double* z, const double* z2) {
  GaussDiag g;
  g.set(var_uu(p, r));
  return g.at(z, z2);
}

double ConvParams::prior_var(int q) const {
  std::vector<double> zero(D, 0.0);
  return kff(*this, q, q, zero.data(), zero.data());
}

}  // namespace r2d::gp
