#include "core/experience/appearance_memory.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "core/experience/binary_record.hpp"
#include "core/experience/experience_memory.hpp"
#include "core/file_output.hpp"

namespace r2d {

namespace {
constexpr char kMagic[8] = {'R', '2', 'D', 'A', 'P', 'P', 'X', '1'};
constexpr uint32_t kFormatVersion = 1;
}  // namespace

double AppearanceKernel::weight(double d2) const { return std::exp(-0.5 * d2 / (length * length)); }

void AppearanceKernel::check() const {
  for (double s : scale)
    if (!(s > 0) || !std::isfinite(s))
      throw std::invalid_argument("appearance kernel: a descriptor's scale is not positive");
  if (!(length > 0) || !std::isfinite(length))
    throw std::invalid_argument("appearance kernel: length is not positive");
  for (int q = 0; q < kExperienceOutputs; ++q) {
    if (!(prior_count[q] > 0) || !std::isfinite(prior_count[q]))
      throw std::invalid_argument("appearance kernel: a prior count is not positive");
    if (!(share[q] >= 0 && share[q] <= 1))
      throw std::invalid_argument("appearance kernel: a share is outside [0, 1]");
  }
}

AppearanceMemory::AppearanceMemory(const AppearanceKernel& k, const AppearanceSpec& s)
    : kernel_(k), spec_(s) {
  k.check();
  if (s.prototypes < 2 || s.prototypes > 4096 || !(s.merge > 0) || !(s.max_count >= 1) ||
      !(s.min_weight > 0 && s.min_weight < 1))
    throw std::invalid_argument("AppearanceMemory: unusable shape");
  protos_.assign(static_cast<size_t>(s.prototypes), Prototype{});
  for (int d = 0; d < kAppearanceDescriptors; ++d)
    inv_scale_[d] = static_cast<float>(1.0 / k.scale[d]);
  max_d2_ = -2.0 * k.length * k.length * std::log(s.min_weight) * (1 + 1e-9);
}

size_t AppearanceMemory::bytes() const { return protos_.size() * sizeof(Prototype); }

double AppearanceMemory::scaled_d2(const Prototype& p, const float* q) const {
  float s = 0;
  for (int d = 0; d < kAppearanceDescriptors; ++d) {
    const float e = p.centre[d] - q[d];
    s += e * e;
  }
  return static_cast<double>(s) / kAppearanceDescriptors;
}

size_t AppearanceMemory::merge_closest_pair() {
  size_t bi = 0, bj = 1;
  double bd = -1;
  for (size_t i = 0; i < protos_.size(); ++i)
    for (size_t j = i + 1; j < protos_.size(); ++j) {
      const double d2 = scaled_d2(protos_[i], protos_[j].centre);
      if (bd < 0 || d2 < bd) {
        bd = d2;
        bi = i;
        bj = j;
      }
    }
  Prototype& a = protos_[bi];
  const Prototype& b = protos_[bj];
  const float n = a.count + b.count;
  for (int d = 0; d < kAppearanceDescriptors; ++d)
    a.centre[d] = (a.centre[d] * a.count + b.centre[d] * b.count) / n;
  for (int o = 0; o < kExperienceOutputs; ++o) a.sum[o] += b.sum[o];
  a.count = n;
  if (a.count > spec_.max_count) {
    const float keep = static_cast<float>(spec_.max_count / a.count);
    a.count *= keep;
    for (float& v : a.sum) v *= keep;
  }
  a.utime = std::max(a.utime, b.utime);
  protos_[bj] = Prototype{};
  return bj;
}

bool AppearanceMemory::add(const double* descriptors, int64_t utime,
                           const std::array<double, kExperienceOutputs>& residual) {
  float q[kAppearanceDescriptors];
  for (int d = 0; d < kAppearanceDescriptors; ++d) {
    if (!std::isfinite(descriptors[d])) return false;
    q[d] = static_cast<float>(descriptors[d]) * inv_scale_[d];
  }
  for (double r : residual)
    if (!std::isfinite(r)) return false;
  // The nearest prototype; a look beyond merge of every prototype starts
  // one, in a free slot or, with none, in the slot the two prototypes that
  // look most alike free by merging (coverage of the looks is kept, and
  // the ground that is rarer on the route is not pushed out by the
  // commoner).
  size_t best = protos_.size(), free = protos_.size();
  double best_d2 = 0;
  for (size_t k = 0; k < protos_.size(); ++k) {
    const Prototype& p = protos_[k];
    if (!p.used) {
      if (free == protos_.size()) free = k;
      continue;
    }
    const double d2 = scaled_d2(p, q);
    if (best == protos_.size() || d2 < best_d2) {
      best = k;
      best_d2 = d2;
    }
  }
  const double merge = spec_.merge * kernel_.length;
  if (best == protos_.size() || best_d2 > merge * merge) {
    if (free == protos_.size()) free = merge_closest_pair();
    best = free;
    Prototype fresh{};
    std::copy(q, q + kAppearanceDescriptors, fresh.centre);
    fresh.used = 1;
    protos_[best] = fresh;
  }
  Prototype& p = protos_[best];
  if (p.count + 1 > spec_.max_count) {
    const float keep = static_cast<float>((spec_.max_count - 1) / p.count);
    p.count *= keep;
    for (float& v : p.sum) v *= keep;
  }
  p.count += 1;
  const float step = 1.0f / p.count;
  for (int d = 0; d < kAppearanceDescriptors; ++d) p.centre[d] += (q[d] - p.centre[d]) * step;
  for (int o = 0; o < kExperienceOutputs; ++o) p.sum[o] += static_cast<float>(residual[o]);
  p.utime = utime;
  ++states_;
  return true;
}

int AppearanceMemory::weigh(const double* descriptors, AppearanceWeights* out) const {
  *out = AppearanceWeights{};
  float q[kAppearanceDescriptors];
  for (int d = 0; d < kAppearanceDescriptors; ++d) {
    if (!std::isfinite(descriptors[d])) return 0;
    q[d] = static_cast<float>(descriptors[d]) * inv_scale_[d];
  }
  for (const Prototype& p : protos_) {
    if (!p.used) continue;
    const double d2 = scaled_d2(p, q);
    if (d2 > max_d2_) continue;  // below min_weight: no exp taken
    const double w = kernel_.weight(d2);
    if (w < spec_.min_weight) continue;
    ++out->prototypes;
    out->count += w * p.count;
    for (int o = 0; o < kExperienceOutputs; ++o) out->sum[o] += w * p.sum[o];
  }
  return out->prototypes;
}

void AppearanceKernel::correct(const AppearanceWeights& w, ExperienceCorrection* out) const {
  *out = ExperienceCorrection{};
  out->sites = w.prototypes;
  if (w.prototypes == 0) return;
  for (int o = 0; o < kExperienceOutputs; ++o) {
    const double lambda = prior_count[o];
    out->mean[o] = share[o] * w.sum[o] / (lambda + w.count);
    // Of the residual's variance, the appearance-borne part (1 / (1 +
    // lambda)) times how much of it the prototypes pin down.
    out->explained[o] = share[o] * (w.count / (lambda + w.count)) / (1 + lambda);
  }
}

bool AppearanceMemory::condition(const double* descriptors, ExperienceCorrection* out) const {
  AppearanceWeights w;
  weigh(descriptors, &w);
  kernel_.correct(w, out);
  return w.prototypes > 0;
}

AppearanceMemoryStats AppearanceMemory::stats() const {
  AppearanceMemoryStats st;
  st.states = states_;
  for (const Prototype& p : protos_) {
    if (!p.used) continue;
    ++st.prototypes;
    if (st.oldest_utime == 0 || p.utime < st.oldest_utime) st.oldest_utime = p.utime;
    st.newest_utime = std::max(st.newest_utime, p.utime);
  }
  return st;
}

void AppearanceMemory::copy_from(const AppearanceMemory& o) {
  if (o.protos_.size() != protos_.size())
    throw std::invalid_argument("AppearanceMemory::copy_from: another shape");
  std::copy(o.protos_.begin(), o.protos_.end(), protos_.begin());
  states_ = o.states_;
}

void AppearanceMemory::save(const std::string& path, const std::string& model_id,
                            uint64_t config_hash) const {
  std::string b(kMagic, sizeof kMagic);
  put_bytes(&b, kFormatVersion);
  put_text(&b, model_id);
  put_bytes(&b, config_hash);
  put_bytes(&b, static_cast<int32_t>(kAppearanceDescriptors));
  put_bytes(&b, static_cast<int32_t>(protos_.size()));
  put_bytes(&b, static_cast<int64_t>(states_));
  for (const Prototype& p : protos_) put_bytes(&b, p);
  seal_record(&b);
  write_file_atomically(path, b, true);
}

void AppearanceMemory::load(const std::string& path, const std::string& model_id,
                            uint64_t config_hash) {
  const std::string b = read_record_file(path);
  check_record(b, path, kMagic, "an r2d appearance experience file");
  RecordReader r{b, path, sizeof kMagic};
  check_record_tags(&r, kFormatVersion, model_id, config_hash);
  const int32_t descriptors = r.get<int32_t>(), n = r.get<int32_t>();
  if (descriptors != kAppearanceDescriptors || n != static_cast<int32_t>(protos_.size()))
    throw std::runtime_error(path +
                             ": prototypes of another shape (experience.appearance_prototypes "
                             "or the descriptors changed)");
  const int64_t states = r.get<int64_t>();
  std::vector<Prototype> fresh(protos_.size());
  for (Prototype& p : fresh) {
    p = r.get<Prototype>();
    if (p.used != 0 && p.used != 1)
      throw std::runtime_error(path + ": a prototype neither used nor free");
    if (!p.used) continue;
    if (!(p.count > 0 && p.count <= spec_.max_count + 1e-3))
      throw std::runtime_error(path + ": a prototype's count is outside (0, max_count]");
    for (float v : p.centre)
      if (!std::isfinite(v)) throw std::runtime_error(path + ": a non-finite value");
    for (float v : p.sum)
      if (!std::isfinite(v)) throw std::runtime_error(path + ": a non-finite value");
  }
  if (r.at + 8 != b.size()) throw std::runtime_error(path + ": trailing bytes");
  protos_.swap(fresh);
  states_ = states;
}

}  // namespace r2d
