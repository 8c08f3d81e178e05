#include <osteon/anatomy/geometry.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace osteon {

glm::dvec3 barycentre(std::span<const glm::dvec3> points,
                      std::span<const std::uint32_t> indices) noexcept {
  if (indices.empty()) return glm::dvec3(0.0);
  const glm::dvec3 ref = points[indices[0]];
  glm::dvec3 sum(0.0);
  glm::dvec3 comp(0.0);  // Kahan compensation: exact enough for millions of vertices
  for (const auto i : indices) {
    const glm::dvec3 y = (points[i] - ref) - comp;
    const glm::dvec3 t = sum + y;
    comp = (t - sum) - y;
    sum = t;
  }
  return ref + sum / static_cast<double>(indices.size());
}

bool solve_linear(int n, double a[4][4], double b[4], double x[4]) noexcept {
  double scale = 0.0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) scale = std::max(scale, std::abs(a[i][j]));
  if (!(scale > 0.0) || !std::isfinite(scale)) return false;
  for (int col = 0; col < n; ++col) {
    int piv = col;
    for (int r = col + 1; r < n; ++r)
      if (std::abs(a[r][col]) > std::abs(a[piv][col])) piv = r;
    if (std::abs(a[piv][col]) <= 1e-300 || std::abs(a[piv][col]) < 1e-15 * scale) return false;
    if (piv != col) {
      for (int j = 0; j < n; ++j) std::swap(a[piv][j], a[col][j]);
      std::swap(b[piv], b[col]);
    }
    for (int r = col + 1; r < n; ++r) {
      const double f = a[r][col] / a[col][col];
      for (int j = col; j < n; ++j) a[r][j] -= f * a[col][j];
      b[r] -= f * b[col];
    }
  }
  for (int i = n - 1; i >= 0; --i) {
    double s = b[i];
    for (int j = i + 1; j < n; ++j) s -= a[i][j] * x[j];
    x[i] = s / a[i][i];
  }
  return true;
}

glm::dvec3 symmetric_eigenvalues(const glm::dmat3& m) noexcept {
  double a[3][3];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) a[i][j] = 0.5 * (m[i][j] + m[j][i]);
  for (int sweep = 0; sweep < 50; ++sweep) {
    const double off = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
    const double diag = a[0][0] * a[0][0] + a[1][1] * a[1][1] + a[2][2] * a[2][2];
    if (off <= 1e-32 * diag || off == 0.0) break;
    for (int p = 0; p < 2; ++p) {
      for (int q = p + 1; q < 3; ++q) {
        if (a[p][q] == 0.0) continue;
        const double theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
        const double t = (theta >= 0 ? 1.0 : -1.0) / (std::abs(theta) + std::sqrt(theta * theta + 1.0));
        const double c = 1.0 / std::sqrt(t * t + 1.0);
        const double s = t * c;
        for (int k = 0; k < 3; ++k) {  // A <- J^T A J
          const double akp = a[k][p], akq = a[k][q];
          a[k][p] = c * akp - s * akq;
          a[k][q] = s * akp + c * akq;
        }
        for (int k = 0; k < 3; ++k) {
          const double apk = a[p][k], aqk = a[q][k];
          a[p][k] = c * apk - s * aqk;
          a[q][k] = s * apk + c * aqk;
        }
      }
    }
  }
  double e[3] = {a[0][0], a[1][1], a[2][2]};
  std::sort(e, e + 3);
  return {e[0], e[1], e[2]};
}

namespace {

struct Normalised {
  glm::dvec3 mean{0.0};
  double scale = 1.0;
};

// Weighted Levenberg-Marquardt on r_i = |q_i - c| - R in normalised coordinates.
int refine_geometric(std::span<const glm::dvec3> q, std::span<const double> w, glm::dvec3& c,
                     double& r) {
  auto cost = [&](const glm::dvec3& cc, double rr) {
    double s = 0.0;
    for (std::size_t i = 0; i < q.size(); ++i) {
      const double d = glm::length(q[i] - cc) - rr;
      s += w[i] * d * d;
    }
    return s;
  };
  double lambda = 1e-3;
  double f = cost(c, r);
  int it = 0;
  for (; it < 200; ++it) {
    double jtj[4][4] = {};
    double jtr[4] = {};
    double lever = 0.0;  // sum of w |q - c|^2, for the cost's rounding noise below
    for (std::size_t i = 0; i < q.size(); ++i) {
      if (w[i] == 0.0) continue;
      const glm::dvec3 d = q[i] - c;
      const double len = glm::length(d);
      if (len == 0.0) continue;
      lever += w[i] * len * len;
      const double res = len - r;
      const double j[4] = {-d.x / len, -d.y / len, -d.z / len, -1.0};
      for (int a = 0; a < 4; ++a) {
        jtr[a] += w[i] * j[a] * res;
        for (int b = 0; b < 4; ++b) jtj[a][b] += w[i] * j[a] * j[b];
      }
    }
    // Near the optimum a Gauss-Newton step changes the cost by less than the cost's own
    // rounding noise (each residual carries an error of about eps |q - c|, so the sum carries
    // about 2 eps sqrt(f * lever)). Comparing nf with f there is a coin toss that depends on the
    // platform's rounding (aarch64 contracts a*b+c into FMA, x86-64 does not): a step whose cost
    // is within that noise is accepted, and convergence is judged by the step's size instead.
    const double noise = 16.0 * std::numeric_limits<double>::epsilon() * std::sqrt(f * lever);
    const double tiny_step = 1e-13 * (1.0 + glm::length(c) + std::abs(r));
    bool improved = false;
    for (int attempt = 0; attempt < 30 && !improved; ++attempt) {
      double a[4][4];
      double b[4];
      double step[4];
      for (int i = 0; i < 4; ++i) {
        for (int k = 0; k < 4; ++k) a[i][k] = jtj[i][k];
        a[i][i] += lambda * (jtj[i][i] + 1e-12);
        b[i] = -jtr[i];
      }
      if (!solve_linear(4, a, b, step)) {
        lambda *= 10.0;
        continue;
      }
      const glm::dvec3 nc = c + glm::dvec3(step[0], step[1], step[2]);
      const double nr = r + step[3];
      const double nf = cost(nc, nr);
      const double step_norm = std::sqrt(step[0] * step[0] + step[1] * step[1] +
                                         step[2] * step[2] + step[3] * step[3]);
      if (nf <= f + noise) {
        c = nc;
        r = nr;
        f = nf;
        lambda = std::max(lambda * 0.1, 1e-12);
        improved = true;
        if (step_norm < tiny_step) return it + 1;
      } else {
        lambda *= 10.0;
        if (step_norm < tiny_step) return it + 1;
      }
    }
    if (!improved) break;
  }
  return it;
}

std::expected<SphereFit, SphereFitError> fit_impl(std::span<const glm::dvec3> points,
                                                  std::span<const std::uint32_t> indices,
                                                  bool robust) {
  const std::size_t n = indices.size();
  if (n < 4) return std::unexpected(SphereFitError::too_few_points);
  Normalised nz;
  nz.mean = barycentre(points, indices);
  glm::dmat3 cov(0.0);
  for (const auto i : indices) {
    const glm::dvec3 d = points[i] - nz.mean;
    cov += glm::outerProduct(d, d);
  }
  cov /= static_cast<double>(n);
  const glm::dvec3 ev = symmetric_eigenvalues(cov);
  if (!(ev.z > 0.0) || ev.x < 1e-12 * ev.z) return std::unexpected(SphereFitError::coplanar);
  nz.scale = std::sqrt(ev.x + ev.y + ev.z);
  std::vector<glm::dvec3> q(n);
  for (std::size_t k = 0; k < n; ++k) q[k] = (points[indices[k]] - nz.mean) / nz.scale;

  // Algebraic start (Kasa): |q|^2 = 2 c.q + k, linear least squares via normal equations.
  double ata[4][4] = {};
  double atb[4] = {};
  for (const auto& p : q) {
    const double row[4] = {2.0 * p.x, 2.0 * p.y, 2.0 * p.z, 1.0};
    const double rhs = glm::dot(p, p);
    for (int a = 0; a < 4; ++a) {
      atb[a] += row[a] * rhs;
      for (int b = 0; b < 4; ++b) ata[a][b] += row[a] * row[b];
    }
  }
  double sol[4];
  if (!solve_linear(4, ata, atb, sol)) return std::unexpected(SphereFitError::coplanar);
  glm::dvec3 c(sol[0], sol[1], sol[2]);
  const double r2 = sol[3] + glm::dot(c, c);
  double r = r2 > 0.0 ? std::sqrt(r2) : 1.0;

  std::vector<double> w(n, 1.0);
  int iterations = refine_geometric(q, w, c, r);
  std::size_t outliers = 0;
  if (robust) {
    // Least median of squares start: spheres through random 4-point samples (deterministic),
    // scored by the median absolute residual; the best replaces the plain fit as the start of
    // the reweighting when it explains the majority better.
    auto median_abs = [&](const glm::dvec3& cc, double rr) {
      std::vector<double> a(n);
      for (std::size_t k = 0; k < n; ++k) a[k] = std::abs(glm::length(q[k] - cc) - rr);
      std::nth_element(a.begin(), a.begin() + static_cast<std::ptrdiff_t>(n / 2), a.end());
      return a[n / 2];
    };
    double best = median_abs(c, r);
    std::uint64_t state = 0x9E3779B97F4A7C15ull ^ n;
    auto next = [&]() {  // splitmix64
      state += 0x9E3779B97F4A7C15ull;
      std::uint64_t z = state;
      z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
      z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
      return static_cast<std::size_t>((z ^ (z >> 31)) % n);
    };
    for (int trial = 0; trial < 300; ++trial) {
      const glm::dvec3* s4[4] = {&q[next()], &q[next()], &q[next()], &q[next()]};
      double a4[4][4];
      double b4[4];
      for (int row = 0; row < 4; ++row) {
        const glm::dvec3& p = *s4[row];
        a4[row][0] = 2.0 * p.x;
        a4[row][1] = 2.0 * p.y;
        a4[row][2] = 2.0 * p.z;
        a4[row][3] = 1.0;
        b4[row] = glm::dot(p, p);
      }
      double x4[4];
      if (!solve_linear(4, a4, b4, x4)) continue;
      const glm::dvec3 cc(x4[0], x4[1], x4[2]);
      const double rr2 = x4[3] + glm::dot(cc, cc);
      if (!(rr2 > 0.0) || !std::isfinite(rr2)) continue;
      const double rr = std::sqrt(rr2);
      const double score = median_abs(cc, rr);
      if (score < best) {
        best = score;
        c = cc;
        r = rr;
      }
    }
    std::vector<double> absres(n);
    for (int round = 0; round < 30; ++round) {
      for (std::size_t k = 0; k < n; ++k) absres[k] = std::abs(glm::length(q[k] - c) - r);
      std::vector<double> tmp = absres;
      std::nth_element(tmp.begin(), tmp.begin() + static_cast<std::ptrdiff_t>(n / 2), tmp.end());
      const double sigma = std::max(1.4826 * tmp[n / 2], 1e-9 * std::abs(r));
      const double cut = 4.685 * sigma;
      outliers = 0;
      for (std::size_t k = 0; k < n; ++k) {
        const double u = absres[k] / cut;
        w[k] = u < 1.0 ? (1.0 - u * u) * (1.0 - u * u) : 0.0;
        if (w[k] == 0.0) ++outliers;
      }
      const glm::dvec3 c0 = c;
      const double r0 = r;
      iterations += refine_geometric(q, w, c, r);
      if (glm::length(c - c0) + std::abs(r - r0) < 1e-13) break;
    }
  }
  if (!std::isfinite(r) || !std::isfinite(c.x) || !std::isfinite(c.y) || !std::isfinite(c.z))
    return std::unexpected(SphereFitError::did_not_converge);

  SphereFit fit;
  fit.centre = nz.mean + c * nz.scale;
  fit.radius = std::abs(r) * nz.scale;
  fit.points = n;
  fit.outliers = outliers;
  fit.iterations = iterations;
  double ss = 0.0;
  double used = 0.0;
  glm::dvec3 mean_dir(0.0);
  for (std::size_t k = 0; k < n; ++k) {
    if (w[k] == 0.0) continue;
    const glm::dvec3 d = points[indices[k]] - fit.centre;
    const double len = glm::length(d);
    const double res = len - fit.radius;
    ss += res * res;
    used += 1.0;
    fit.max_residual = std::max(fit.max_residual, std::abs(res));
    if (len > 0.0) mean_dir += d / len;
  }
  fit.rms = used > 0.0 ? std::sqrt(ss / used) : 0.0;
  const double md = glm::length(mean_dir) / std::max(used, 1.0);
  if (md < 1e-9) {
    fit.cap_half_angle_deg = 180.0;
  } else {
    const glm::dvec3 m = mean_dir / (md * used);
    double min_cos = 1.0;
    for (std::size_t k = 0; k < n; ++k) {
      if (w[k] == 0.0) continue;
      const glm::dvec3 d = points[indices[k]] - fit.centre;
      const double len = glm::length(d);
      if (len > 0.0) min_cos = std::min(min_cos, glm::dot(d / len, m));
    }
    fit.cap_half_angle_deg = std::acos(std::clamp(min_cos, -1.0, 1.0)) * 180.0 / std::numbers::pi;
  }
  return fit;
}

}  // namespace

std::expected<SphereFit, SphereFitError> fit_sphere(std::span<const glm::dvec3> points,
                                                    std::span<const std::uint32_t> indices) {
  return fit_impl(points, indices, false);
}

std::expected<SphereFit, SphereFitError> fit_sphere_robust(std::span<const glm::dvec3> points,
                                                           std::span<const std::uint32_t> indices) {
  return fit_impl(points, indices, true);
}

}  // namespace osteon
