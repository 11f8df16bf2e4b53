#include "learn/input_selection.hpp"

#include <omp.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <random>

#include "core/gp/exact_gp.hpp"
#include "learn/bounded_minimiser.hpp"
#include "learn/fit.hpp"

namespace r2d {

namespace {

using gp::Matrix;
using gp::Vector;

// The rows of one fold's problem: where the candidates are fitted (the
// decorrelated points outside the fold), where the linear part is fitted
// (every row outside it) and where they are scored (rows in it).
struct FoldRows {
  std::vector<int> gp, linear, scored;
};

Matrix columns(const Matrix& X, const std::vector<int>& rows, const std::vector<int>& inputs) {
  Matrix A(rows.size(), inputs.size());
  for (size_t i = 0; i < rows.size(); ++i)
    for (size_t k = 0; k < inputs.size(); ++k) A(i, k) = X(rows[i], inputs[k]);
  return A;
}

struct LmlProblem {
  const Matrix* X;
  const Vector* y;
};

double lml_objective(unsigned n, const double* x, double* grad, void* data) {
  const auto* P = static_cast<const LmlProblem*>(data);
  const gp::ArdSe p = gp::ArdSe::from_vector(std::vector<double>(x, x + n));
  std::vector<double> g;
  double lml;
  try {
    lml = gp::exact_se_lml(p, *P->X, *P->y, grad ? &g : nullptr);
  } catch (const std::exception&) {
    if (grad) std::fill(grad, grad + n, 0.0);
    return 1e10;
  }
  const double scale = 1.0 / static_cast<double>(P->y->size());
  if (grad)
    for (unsigned j = 0; j < n; ++j) grad[j] = -g[j] * scale;
  return -lml * scale;
}

// Weighted held-out squared error on one fold of output q with inputs A:
// ridge linear part on the fold's complement, then an ML-II ARD GP on its
// decorrelated points' residuals.
double fold_error(const gp::MoData& d, int q, const std::vector<int>& A, const FoldRows& f,
                  const InputSelectionOptions& o) {
  const int k = static_cast<int>(A.size());
  // Linear part on the fold's complement, as the fit's linear mean is.
  const Eigen::VectorXd beta = ridge_coefficients(d, f.linear, A, {q}, 1.0).col(0);
  auto linear_at = [&](int i) {
    double v = beta[0];
    for (int j = 0; j < k; ++j) v += beta[1 + j] * d.X(i, A[j]);
    return v;
  };
  Vector alpha;
  gp::ArdSe best;
  Matrix Xg;
  // Row-major: the kernel reads each input's values contiguously.
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> Xr;
  if (k > 0) {
    Xg = columns(d.X, f.gp, A);
    Vector y(f.gp.size());
    for (size_t i = 0; i < f.gp.size(); ++i) y[i] = d.Y(f.gp[i], q) - linear_at(f.gp[i]);
    const double var =
        std::max(1e-12, y.squaredNorm() / static_cast<double>(std::max<Eigen::Index>(1, y.size())));
    gp::ArdSe p0;
    p0.log_sf2 = std::log(0.5 * var);
    p0.log_len.assign(k, 0.0);
    p0.log_sn2 = std::log(0.5 * var);
    std::vector<double> x = p0.to_vector(), lb(x.size()), ub(x.size());
    lb[0] = std::log(1e-4 * var);
    ub[0] = std::log(10 * var);
    for (int j = 0; j < k; ++j) {
      lb[1 + j] = std::log(o.min_length);
      ub[1 + j] = std::log(o.max_length);
    }
    lb[k + 1] = std::log(1e-3 * var);
    ub[k + 1] = std::log(10 * var);
    LmlProblem P{&Xg, &y};
    minimise_bounded(lml_objective, &P, static_cast<unsigned>(x.size()), x.data(), lb.data(),
                     ub.data(), {o.max_evals, 1e-6, 0});
    best = gp::ArdSe::from_vector(x);
    Xr = Xg;
    Matrix K(Xr.rows(), Xr.rows());
    for (int i = 0; i < Xr.rows(); ++i)
      for (int j = 0; j <= i; ++j) K(i, j) = K(j, i) = best.k(Xr.row(i).data(), Xr.row(j).data());
    K.diagonal().array() += std::exp(best.log_sn2);
    Eigen::LLT<Matrix> llt(K);
    if (llt.info() != Eigen::Success) return NAN;
    alpha = llt.solve(y);
  }
  double err = 0;
  std::vector<double> xs(k);
  for (int i : f.scored) {
    double m = linear_at(i);
    if (k > 0) {
      for (int j = 0; j < k; ++j) xs[j] = d.X(i, A[j]);
      for (int r = 0; r < Xr.rows(); ++r) m += alpha[r] * best.k(xs.data(), Xr.row(r).data());
    }
    const double e = d.Y(i, q) - m;
    err += d.count[i] * e * e;
  }
  return err;
}

}  // namespace

std::vector<uint8_t> select_inputs(const gp::MoData& d, const std::vector<int>& fold, int folds,
                                   const std::vector<int>& fit_rows, const InputSelectionOptions& o,
                                   InputSelectionReport* report,
                                   const std::function<void(const std::string&)>& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  const int N = static_cast<int>(d.X.rows()), D = static_cast<int>(d.X.cols()),
            Q = static_cast<int>(d.Y.cols());
  if (fold.size() != static_cast<size_t>(N) || folds < 2)
    throw std::runtime_error("input selection: needs every row's fold and at least two folds");
  std::mt19937 rng(o.seed);
  std::vector<int> pts = fit_rows;
  std::shuffle(pts.begin(), pts.end(), rng);
  if (static_cast<int>(pts.size()) > o.max_points) pts.resize(o.max_points);
  std::vector<FoldRows> fr(folds);
  for (int i : pts)
    for (int f = 0; f < folds; ++f)
      if (fold[i] != f) fr[f].gp.push_back(i);
  for (int i = 0; i < N; ++i)
    for (int f = 0; f < folds; ++f) (fold[i] == f ? fr[f].scored : fr[f].linear).push_back(i);
  for (FoldRows& f : fr) {
    if (static_cast<int>(f.scored.size()) > o.max_scored) {
      std::shuffle(f.scored.begin(), f.scored.end(), rng);
      f.scored.resize(o.max_scored);
    }
  }
  std::vector<int> usable;  // folds with both a fit and rows to score
  for (int f = 0; f < folds; ++f)
    if (fr[f].gp.size() >= 10 && !fr[f].scored.empty()) usable.push_back(f);
  if (usable.size() < 2)
    throw std::runtime_error("input selection: fewer than two folds with states to fit and score");

  std::vector<uint8_t> mask(static_cast<size_t>(Q) * D, 0);
  InputSelectionReport rep;
  rep.outputs.resize(Q);
  rep.points = static_cast<int>(pts.size());
  rep.folds = static_cast<int>(usable.size());
  const int F = static_cast<int>(usable.size());
  for (int q = 0; q < Q; ++q) {
    OutputSelection& s = rep.outputs[q];
    std::vector<int> A;
    std::vector<double> cur(F);
    for (int k = 0; k < F; ++k) cur[k] = fold_error(d, q, A, fr[usable[k]], o);
    const double base = std::accumulate(cur.begin(), cur.end(), 0.0);
    while (static_cast<int>(A.size()) < D) {
      std::vector<int> cand;
      for (int j = 0; j < D; ++j)
        if (std::find(A.begin(), A.end(), j) == A.end()) cand.push_back(j);
      std::vector<double> err(cand.size() * F, NAN);
      const int C = static_cast<int>(cand.size() * F);
#pragma omp parallel for schedule(dynamic) num_threads(std::max(1, o.threads))
      for (int c = 0; c < C; ++c) {
        std::vector<int> B = A;
        B.push_back(cand[c / F]);
        err[c] = fold_error(d, q, B, fr[usable[c % F]], o);
      }
      rep.candidates += C;
      int best = -1, best_improved = 0;
      double best_total = std::numeric_limits<double>::infinity();
      for (size_t c = 0; c < cand.size(); ++c) {
        double total = 0;
        int improved = 0;
        for (int k = 0; k < F; ++k) {
          total += err[c * F + k];
          if (err[c * F + k] < cur[k]) ++improved;
        }
        if (std::isfinite(total) && total < best_total) {
          best_total = total;
          best = static_cast<int>(c);
          best_improved = improved;
        }
      }
      if (best < 0) break;
      const double now = std::accumulate(cur.begin(), cur.end(), 0.0);
      if (!(best_total <= (1 - o.min_gain) * now) || 2 * best_improved <= F) {
        s.next = cand[best];
        s.next_ratio = best_total / base;
        s.next_folds = best_improved;
        break;
      }
      A.push_back(cand[best]);
      s.inputs.push_back(cand[best]);
      s.ratio.push_back(best_total / base);
      for (int k = 0; k < F; ++k) cur[k] = err[best * F + k];
    }
    for (int j : A) mask[static_cast<size_t>(q) * D + j] = 1;
    if (progress) {
      char b[160];
      std::snprintf(b, sizeof b, "[select] output %d: %zu of %d inputs (%d candidates so far)", q,
                    A.size(), D, rep.candidates);
      progress(b);
    }
  }
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (report) *report = rep;
  return mask;
}

std::string selection_text(const OutputSelection& s, const std::vector<std::string>& names) {
  auto name = [&](int j) {
    return j >= 0 && j < static_cast<int>(names.size()) ? names[j] : std::to_string(j);
  };
  std::string t;
  char b[96];
  for (size_t k = 0; k < s.inputs.size(); ++k) {
    std::snprintf(b, sizeof b, "%s%s %.3f", k ? ", " : "", name(s.inputs[k]).c_str(), s.ratio[k]);
    t += b;
  }
  if (t.empty()) t = "none";
  if (s.next >= 0) {
    std::snprintf(b, sizeof b, " (next: %s %.3f, better in %d folds)", name(s.next).c_str(),
                  s.next_ratio, s.next_folds);
    t += b;
  }
  return t;
}

}  // namespace r2d
