#include "experience_memory.hpp"

#include <algorithm>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "core/experience/binary_record.hpp"
#include "core/file_output.hpp"

namespace r2d {

namespace {

constexpr char kMagic[8] = {'R', '2', 'D', 'E', 'X', 'P', 'E', '1'};
constexpr uint32_t kFormatVersion = 1;

}  // namespace

void apply_experience(const ExperienceCorrection& c, double* mean, double* sd, double* p_deform) {
  for (int a = 0; a < kNumAngles; ++a) {
    mean[a] += c.mean[a];
    sd[a] *= std::sqrt(std::max(0.0, 1.0 - c.explained[a]));
  }
  *p_deform = std::clamp(*p_deform + c.mean[kExperienceOutputs - 1], 1e-3, 1 - 1e-3);
}

namespace {
constexpr int kBlock = 8;  // cells per side of an occupancy block
}  // namespace

ExperienceMemory::ExperienceMemory(const ExperienceKernel& k, const ExperienceSpec& s, double side)
    : kernel_(k), spec_(s) {
  if (!(s.site > 0) || s.sectors < 1 || s.sectors > 64 || s.neighbours < 1 || s.neighbours > 64 ||
      !(s.min_weight > 0 && s.min_weight < 1) || !(side > 0) || !(k.length_xy > 0) ||
      !(k.length_yaw > 0))
    throw std::invalid_argument("ExperienceMemory: unusable kernel or layer");
  for (int q = 0; q < kExperienceOutputs; ++q)
    if (!(k.signal_var[q] >= 0) || !(k.noise_var[q] > 0) || !(k.share[q] >= 0 && k.share[q] <= 1))
      throw std::invalid_argument("ExperienceMemory: unusable kernel variances or shares");
  // Whole blocks, so that a block never straddles the circular wrap.
  n_ = (static_cast<int>(std::ceil(side / s.site)) + 2 + kBlock - 1) / kBlock * kBlock;
  nb_ = n_ / kBlock;
  sites_.assign(static_cast<size_t>(n_) * n_ * s.sectors, Site{});
  mask_.assign(static_cast<size_t>(n_) * n_, 0);
  block_.assign(static_cast<size_t>(nb_) * nb_, 0);
  const size_t m = static_cast<size_t>(s.neighbours);
  best_.resize(m);
  best_w_.resize(m);
  px_.resize(m);
  py_.resize(m);
  pc_.resize(m);
  ps_.resize(m);
  rho_.resize(m * m);
  kq_.resize(m);
  u_.resize(m);
  chol_.resize(kExperienceOutputs * m * m);
  alpha_.resize(kExperienceOutputs * m);
}

size_t ExperienceMemory::bytes() const {
  return sites_.size() * sizeof(Site) + mask_.size() * sizeof(uint64_t) +
         block_.size() * sizeof(int32_t) + best_.size() * sizeof(size_t) +
         (best_w_.size() + px_.size() + py_.size() + pc_.size() + ps_.size() + rho_.size() +
          kq_.size() + u_.size() + chol_.size() + alpha_.size()) *
             sizeof(double);
}

namespace {
size_t wrap(int64_t g, int n) {
  const int64_t m = g % n;
  return static_cast<size_t>(m < 0 ? m + n : m);
}
}  // namespace

size_t ExperienceMemory::cell_index(int64_t cx, int64_t cy) const {
  return wrap(cy, n_) * static_cast<size_t>(n_) + wrap(cx, n_);
}

size_t ExperienceMemory::block_index(int64_t cx, int64_t cy) const {
  return (wrap(cy, n_) / kBlock) * static_cast<size_t>(nb_) + wrap(cx, n_) / kBlock;
}

size_t ExperienceMemory::slot(int64_t cx, int64_t cy, int sector) const {
  return cell_index(cx, cy) * static_cast<size_t>(spec_.sectors) + static_cast<size_t>(sector);
}

int ExperienceMemory::sector_of(double yaw) const {
  const double w = 2.0 * M_PI / spec_.sectors;
  const long k = std::lround(yaw / w) % spec_.sectors;
  return static_cast<int>(k < 0 ? k + spec_.sectors : k);
}

void ExperienceMemory::clear_slot(size_t k) {
  if (sites_[k].count == 0) return;
  sites_[k] = Site{};
  const size_t cell = k / static_cast<size_t>(spec_.sectors);
  mask_[cell] &= ~(uint64_t{1} << (k % static_cast<size_t>(spec_.sectors)));
  const size_t cx = cell % static_cast<size_t>(n_), cy = cell / static_cast<size_t>(n_);
  --block_[(cy / kBlock) * static_cast<size_t>(nb_) + cx / kBlock];
}

void ExperienceMemory::rebuild_index() {
  std::fill(mask_.begin(), mask_.end(), 0);
  std::fill(block_.begin(), block_.end(), 0);
  const size_t S = static_cast<size_t>(spec_.sectors);
  for (size_t k = 0; k < sites_.size(); ++k) {
    if (sites_[k].count == 0) continue;
    const size_t cell = k / S;
    mask_[cell] |= uint64_t{1} << (k % S);
    const size_t cx = cell % static_cast<size_t>(n_), cy = cell / static_cast<size_t>(n_);
    ++block_[(cy / kBlock) * static_cast<size_t>(nb_) + cx / kBlock];
  }
  prepared_ = false;
}

void ExperienceMemory::recenter(double x, double y) {
  const int64_t nx = cell_of(x) - n_ / 2, ny = cell_of(y) - n_ / 2;
  if (placed_ && nx == ox_ && ny == oy_) return;
  prepared_ = false;
  if (!placed_ || std::llabs(nx - ox_) >= n_ || std::llabs(ny - oy_) >= n_) {
    std::fill(sites_.begin(), sites_.end(), Site{});
    std::fill(mask_.begin(), mask_.end(), 0);
    std::fill(block_.begin(), block_.end(), 0);
  } else {
    // Clear the columns and rows that leave (their slots are the ones that
    // enter: the layer is circular).
    auto clear_cell = [&](int64_t cx, int64_t cy) {
      if (mask_[cell_index(cx, cy)] == 0) return;
      for (int s = 0; s < spec_.sectors; ++s) clear_slot(slot(cx, cy, s));
    };
    for (int64_t cx = ox_; cx < ox_ + n_; ++cx)
      if (cx < nx || cx >= nx + n_)
        for (int64_t cy = oy_; cy < oy_ + n_; ++cy) clear_cell(cx, cy);
    for (int64_t cy = oy_; cy < oy_ + n_; ++cy)
      if (cy < ny || cy >= ny + n_)
        for (int64_t cx = ox_; cx < ox_ + n_; ++cx) clear_cell(cx, cy);
  }
  ox_ = nx;
  oy_ = ny;
  placed_ = true;
}

bool ExperienceMemory::wants(double x, double y, double yaw) const {
  if (placed_ && !inside(cell_of(x), cell_of(y))) return false;
  return std::hypot(x - last_x_, y - last_y_) >= spec_.spacing ||
         std::fabs(std::remainder(yaw - last_yaw_, 2.0 * M_PI)) >= 0.05;
}

bool ExperienceMemory::add(double x, double y, double yaw, int64_t utime,
                           const std::array<double, kExperienceOutputs>& residual) {
  if (!placed_) recenter(x, y);
  const int64_t cx = cell_of(x), cy = cell_of(y);
  if (!inside(cx, cy)) return false;
  for (double r : residual)
    if (!std::isfinite(r)) return false;
  if (!wants(x, y, yaw)) return false;
  last_x_ = x;
  last_y_ = y;
  last_yaw_ = yaw;
  const int sector = sector_of(yaw);
  Site& s = sites_[slot(cx, cy, sector)];
  if (s.count == 0) {
    mask_[cell_index(cx, cy)] |= uint64_t{1} << sector;
    ++block_[block_index(cx, cy)];
  }
  for (int q = 0; q < kExperienceOutputs; ++q) s.sum[q] += static_cast<float>(residual[q]);
  s.sx += static_cast<float>(x - static_cast<double>(cx) * spec_.site);
  s.sy += static_cast<float>(y - static_cast<double>(cy) * spec_.site);
  s.sc += static_cast<float>(std::cos(yaw));
  s.ss += static_cast<float>(std::sin(yaw));
  ++s.count;
  s.utime = std::max(s.utime, utime);
  ++states_;
  prepared_ = false;
  return true;
}

void ExperienceMemory::prepare(int64_t qx, int64_t qy, int qs) {
  prepared_ = true;
  pcx_ = qx;
  pcy_ = qy;
  psector_ = qs;
  pn_ = 0;
  const int N = spec_.neighbours;
  const double x = (static_cast<double>(qx) + 0.5) * spec_.site;
  const double y = (static_cast<double>(qy) + 0.5) * spec_.site;
  const double yaw = qs * 2.0 * M_PI / spec_.sectors;
  const double cq = std::cos(yaw), sq = std::sin(yaw);
  // Candidates: every site that could weigh min_weight (a site in ring d
  // is at least (d - 1/2) cells from the centre), sectors within a quarter
  // turn.
  const double r_max = std::sqrt(-2.0 * std::log(spec_.min_weight)) * kernel_.length_xy;
  const int reach = std::min(n_ / 2 - 1, static_cast<int>(std::ceil(r_max / spec_.site + 0.5)));
  const int sreach = std::min(spec_.sectors / 2, std::max(1, spec_.sectors / 4));
  uint64_t window = 0;
  for (int ds = -sreach; ds <= sreach; ++ds)
    window |= uint64_t{1} << (((qs + ds) % spec_.sectors + spec_.sectors) % spec_.sectors);
  // Nothing in the blocks the reach touches: no experience near.
  bool any = false;
  for (int64_t by = qy - reach; by <= qy + reach + kBlock - 1 && !any; by += kBlock)
    for (int64_t bx = qx - reach; bx <= qx + reach + kBlock - 1 && !any; bx += kBlock)
      any = block_[block_index(std::min(bx, qx + reach), std::min(by, qy + reach))] > 0;
  if (!any) return;
  int found = 0;
  // Ring by ring outwards; a ring whose nearest possible site weighs less
  // than the N-th kept one cannot change the choice.
  for (int d = 0; d <= reach; ++d) {
    if (found == N && d > 0) {
      const double gap = (d - 0.5) * spec_.site;
      if (std::exp(-0.5 * gap * gap / (kernel_.length_xy * kernel_.length_xy)) <= best_w_[N - 1])
        break;
    }
    for (int64_t cy = qy - d; cy <= qy + d; ++cy) {
      const bool edge_row = cy == qy - d || cy == qy + d;
      for (int64_t cx = qx - d; cx <= qx + d; cx += (edge_row || d == 0) ? 1 : 2 * d) {
        if (!inside(cx, cy)) continue;
        const uint64_t held = mask_[cell_index(cx, cy)] & window;
        if (held == 0) continue;
        for (int sec = 0; sec < spec_.sectors; ++sec) {
          if ((held >> sec & 1u) == 0) continue;
          const size_t k = slot(cx, cy, sec);
          const Site& s = sites_[k];
          const double inv = 1.0 / s.count;
          const double sxp = static_cast<double>(cx) * spec_.site + s.sx * inv;
          const double syp = static_cast<double>(cy) * spec_.site + s.sy * inv;
          // The mean heading as a unit vector (a site's states share a sector).
          const double hn = std::hypot(static_cast<double>(s.sc), static_cast<double>(s.ss));
          const double sc = hn > 0 ? s.sc / hn : 1.0, ss = hn > 0 ? s.ss / hn : 0.0;
          const double dx = sxp - x, dy = syp - y;
          const double w = kernel_.rho_cos(dx * dx + dy * dy, sc * cq + ss * sq);
          if (w < spec_.min_weight) continue;
          // Keep the N heaviest, sorted by weight (insertion; ties keep the
          // earlier, so the choice is deterministic).
          if (found >= N && w <= best_w_[N - 1]) continue;
          int at = found < N ? found : N - 1;
          while (at > 0 && best_w_[at - 1] < w) {
            best_[at] = best_[at - 1];
            best_w_[at] = best_w_[at - 1];
            px_[at] = px_[at - 1];
            py_[at] = py_[at - 1];
            pc_[at] = pc_[at - 1];
            ps_[at] = ps_[at - 1];
            --at;
          }
          best_[at] = k;
          best_w_[at] = w;
          px_[at] = sxp;
          py_[at] = syp;
          pc_[at] = sc;
          ps_[at] = ss;
          found = std::min(N, found + 1);
        }
      }
    }
  }
  pn_ = found;
  const int n = found;
  for (int i = 0; i < n; ++i) {
    rho_[static_cast<size_t>(i) * n + i] = 1.0;
    for (int j = 0; j < i; ++j) {
      const double dx = px_[i] - px_[j], dy = py_[i] - py_[j];
      const double r = kernel_.rho_cos(dx * dx + dy * dy, pc_[i] * pc_[j] + ps_[i] * ps_[j]);
      rho_[static_cast<size_t>(i) * n + j] = r;
      rho_[static_cast<size_t>(j) * n + i] = r;
    }
  }
  const size_t NN = static_cast<size_t>(N) * N;
  for (int q = 0; q < kExperienceOutputs; ++q) {
    const double sv = kernel_.signal_var[q];
    double* L = chol_.data() + q * NN;
    double* al = alpha_.data() + static_cast<size_t>(q) * N;
    pok_[q] = false;
    if (!(sv > 0) || n == 0) continue;
    for (size_t e = 0; e < static_cast<size_t>(n) * n; ++e) L[e] = sv * rho_[e];
    for (int i = 0; i < n; ++i) {
      L[static_cast<size_t>(i) * n + i] += kernel_.noise_var[q];
      const Site& s = sites_[best_[i]];
      al[i] = static_cast<double>(s.sum[q]) / s.count;
    }
    if (!cholesky_in_place(L, n, n)) continue;
    cholesky_solve_in_place(L, n, n, al);  // K^-1 r
    pok_[q] = true;
  }
}

bool ExperienceMemory::condition(double x, double y, double yaw, ExperienceCorrection* out) {
  *out = ExperienceCorrection{};
  if (!placed_) return false;
  const int64_t qx = cell_of(x), qy = cell_of(y);
  const int qs = sector_of(yaw);
  if (!prepared_ || qx != pcx_ || qy != pcy_ || qs != psector_) prepare(qx, qy, qs);
  const int n = pn_;
  if (n == 0) return false;
  const double cq = std::cos(yaw), sq = std::sin(yaw);
  for (int i = 0; i < n; ++i) {
    const double dx = px_[i] - x, dy = py_[i] - y;
    kq_[i] = kernel_.rho_cos(dx * dx + dy * dy, pc_[i] * cq + ps_[i] * sq);
  }
  const int N = spec_.neighbours;
  const size_t NN = static_cast<size_t>(N) * N;
  for (int q = 0; q < kExperienceOutputs; ++q) {
    if (!pok_[q]) continue;
    const double sv = kernel_.signal_var[q];
    const double* L = chol_.data() + q * NN;
    const double* al = alpha_.data() + static_cast<size_t>(q) * N;
    double mean = 0;
    for (int i = 0; i < n; ++i) mean += sv * kq_[i] * al[i];
    // k^T K^-1 k through the factor: solve L u = k, then |u|^2.
    double* u = u_.data();
    double expl = 0;
    for (int i = 0; i < n; ++i) {
      double v = sv * kq_[i];
      for (int j = 0; j < i; ++j) v -= L[static_cast<size_t>(i) * n + j] * u[j];
      u[i] = v / L[static_cast<size_t>(i) * n + i];
      expl += u[i] * u[i];
    }
    // A mean shrunk by s leaves the residual variance reduced by
    // (2s - s^2) times what the full posterior mean explains.
    const double s = kernel_.share[q];
    out->mean[q] = s * mean;
    out->explained[q] = std::clamp((2 * s - s * s) * expl / (sv + kernel_.noise_var[q]), 0.0, 1.0);
  }
  out->sites = n;
  return true;
}

ExperienceMemoryStats ExperienceMemory::stats() const {
  ExperienceMemoryStats st;
  st.states = states_;
  for (const Site& s : sites_) {
    if (s.count == 0) continue;
    ++st.sites;
    if (st.oldest_utime == 0 || s.utime < st.oldest_utime) st.oldest_utime = s.utime;
    st.newest_utime = std::max(st.newest_utime, s.utime);
  }
  return st;
}

void ExperienceMemory::copy_from(const ExperienceMemory& o) {
  if (o.sites_.size() != sites_.size() || o.spec_.sectors != spec_.sectors)
    throw std::invalid_argument("ExperienceMemory::copy_from: another shape");
  std::copy(o.sites_.begin(), o.sites_.end(), sites_.begin());
  ox_ = o.ox_;
  oy_ = o.oy_;
  placed_ = o.placed_;
  states_ = o.states_;
  last_x_ = o.last_x_;
  last_y_ = o.last_y_;
  last_yaw_ = o.last_yaw_;
  std::copy(o.mask_.begin(), o.mask_.end(), mask_.begin());
  std::copy(o.block_.begin(), o.block_.end(), block_.begin());
  prepared_ = false;
}

void ExperienceMemory::save(const std::string& path, const std::string& model_id,
                            uint64_t config_hash, const std::string& world_frame) const {
  std::string b(kMagic, sizeof kMagic);
  put_bytes(&b, kFormatVersion);
  put_text(&b, model_id);
  put_bytes(&b, config_hash);
  put_text(&b, world_frame);
  put_bytes(&b, spec_.site);
  put_bytes(&b, static_cast<int32_t>(spec_.sectors));
  put_bytes(&b, static_cast<int32_t>(n_));
  put_bytes(&b, ox_);
  put_bytes(&b, oy_);
  put_bytes(&b, static_cast<int64_t>(states_));
  uint64_t occupied = 0;
  for (const Site& s : sites_) occupied += s.count > 0;
  put_bytes(&b, occupied);
  for (int64_t cy = oy_; cy < oy_ + n_; ++cy)
    for (int64_t cx = ox_; cx < ox_ + n_; ++cx)
      for (int sec = 0; sec < spec_.sectors; ++sec) {
        const Site& s = sites_[slot(cx, cy, sec)];
        if (s.count == 0) continue;
        put_bytes(&b, cx);
        put_bytes(&b, cy);
        put_bytes(&b, static_cast<int32_t>(sec));
        put_bytes(&b, s);
      }
  seal_record(&b);
  write_file_atomically(path, b, true);
}

void ExperienceMemory::load(const std::string& path, const std::string& model_id,
                            uint64_t config_hash, const std::string& world_frame) {
  const std::string b = read_record_file(path);
  check_record(b, path, kMagic, "an r2d experience file");
  RecordReader r{b, path, sizeof kMagic};
  check_record_tags(&r, kFormatVersion, model_id, config_hash);
  const std::string frame = r.text();
  if (frame != world_frame)
    throw std::runtime_error(path + ": in world frame '" + frame + "', this rover maps in '" +
                             world_frame + "' (experience.world_frame)");
  const double site = r.get<double>();
  const int32_t sectors = r.get<int32_t>(), n = r.get<int32_t>();
  if (site != spec_.site || sectors != spec_.sectors || n != n_)
    throw std::runtime_error(path +
                             ": sites of another size or layout (experience.site, "
                             "experience.sectors or the map's size changed)");
  const int64_t ox = r.get<int64_t>(), oy = r.get<int64_t>();
  const int64_t states = r.get<int64_t>();
  const uint64_t occupied = r.get<uint64_t>();
  if (occupied > sites_.size())
    throw std::runtime_error(path + ": more sites than the layer holds");
  // Read it all before touching this memory: a refused file leaves it as it was.
  std::vector<Site> fresh(sites_.size(), Site{});
  const int64_t keep_x = ox_, keep_y = oy_;
  ox_ = ox;
  oy_ = oy;
  try {
    for (uint64_t k = 0; k < occupied; ++k) {
      const int64_t cx = r.get<int64_t>(), cy = r.get<int64_t>();
      const int32_t sec = r.get<int32_t>();
      const Site s = r.get<Site>();
      if (!inside(cx, cy) || sec < 0 || sec >= spec_.sectors || s.count <= 0)
        throw std::runtime_error(path + ": a site outside the layer or empty");
      for (float v : {s.sum[0], s.sum[1], s.sum[2], s.sum[3], s.sum[4], s.sx, s.sy, s.sc, s.ss})
        if (!std::isfinite(v)) throw std::runtime_error(path + ": a site holds a non-finite value");
      fresh[slot(cx, cy, sec)] = s;
    }
    if (r.at + 8 != b.size()) throw std::runtime_error(path + ": trailing bytes");
  } catch (...) {
    ox_ = keep_x;
    oy_ = keep_y;
    throw;
  }
  sites_.swap(fresh);
  rebuild_index();
  states_ = states;
  placed_ = true;
}

}  // namespace r2d
