#include "rstdem/pipeline/calibrate/calibrate.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include <boost/math/distributions/students_t.hpp>

#include "rstdem/pipeline/calibrate/design.hpp"
#include "rstdem/pipeline/compare/compare.hpp"  // nrmse: one definition, the comparison's
#include "rstdem/pipeline/calibrate/optimise.hpp"
#include "rstdem/pipeline/calibrate/surrogate.hpp"

namespace rstdem::pipeline {

using nlohmann::json;


// ---------------------------------------------------------------- least squares
// Forward-difference step in the unit box: ModelEvaluator::jacobian_step() (1e-4 for closed forms: far above
// round-off, far below curvature scales; a secant over a large step for the chaotic DEM replay).

Eigen::MatrixXd weighted_jacobian(ModelEvaluator& ev, const std::vector<TestCondition>& cond, const Eigen::VectorXd& se,
                                  const ParameterSpace& space, const ParameterSet& at, const std::vector<double>* m0_in) {
  const std::vector<double> m0 = m0_in ? *m0_in : ev.evaluate(at, cond);
  const std::vector<double> u0 = space.to_unit(at);
  Eigen::MatrixXd J(cond.size(), space.size());
  for (std::size_t j = 0; j < space.size(); ++j) {
    std::vector<double> u = u0;
    const double step = ev.jacobian_step();
    const double h = u0[j] + step <= 1.0 ? step : -step;
    u[j] += h;
    const auto m1 = ev.evaluate(space.from_unit(u, at), cond);
    const double dtheta = space.from_unit(j, u[j]) - space.from_unit(j, u0[j]);
    for (std::size_t i = 0; i < cond.size(); ++i) J(i, j) = (m1[i] - m0[i]) / dtheta / se[i];
  }
  return J;
}

LeastSquaresResult fit_least_squares(ModelEvaluator& ev, const std::vector<MeasuredPoint>& pts, const ParameterSpace& space,
                                     const ParameterSet& base, int n_starts, int max_iter) {
  const auto cond = conditions_of(pts);
  const Eigen::VectorXd y = measured_means(pts), se = standard_errors(pts);
  const std::size_t p = space.size();
  auto resid = [&](const std::vector<double>& u, std::vector<double>* m_out) {
    const auto m = ev.evaluate(space.from_unit(u, base), cond);
    if (m_out) *m_out = m;
    Eigen::VectorXd e(m.size());
    for (std::size_t i = 0; i < m.size(); ++i) e[i] = (m[i] - y[i]) / se[i];
    return e;
  };
  auto jac_u = [&](const std::vector<double>& u, const Eigen::VectorXd& e0) {
    Eigen::MatrixXd J(cond.size(), p);
    for (std::size_t j = 0; j < p; ++j) {
      std::vector<double> v = u;
      const double step = ev.jacobian_step();
      const double h = u[j] + step <= 1.0 ? step : -step;
      v[j] += h;
      J.col(j) = (resid(v, nullptr) - e0) / h;
    }
    return J;
  };
  std::vector<std::vector<double>> starts;
  {
    std::vector<double> u0(p, 0.5);
    for (std::size_t j = 0; j < p; ++j)
      if (auto it = base.find(space[j].name); it != base.end()) u0[j] = std::clamp(space.to_unit(j, it->second), 0.0, 1.0);
    starts.push_back(u0);
    for (const auto& h : halton(std::size_t(std::max(n_starts - 1, 0)), p, 1)) starts.push_back(h);
  }
  LeastSquaresResult best;
  best.chi2 = std::numeric_limits<double>::infinity();
  for (const auto& start : starts) {
    std::vector<double> u = start;
    Eigen::VectorXd e = resid(u, nullptr);
    double chi2 = e.squaredNorm(), lambda = 1e-3;
    int it = 0;
    for (; it < max_iter; ++it) {
      const Eigen::MatrixXd J = jac_u(u, e);
      const Eigen::MatrixXd A = J.transpose() * J;
      const Eigen::VectorXd g = J.transpose() * e;
      bool accepted = false;
      for (int k = 0; k < 12 && !accepted; ++k) {
        Eigen::MatrixXd Ad = A;
        Ad.diagonal() += lambda * (A.diagonal().array() + 1e-12).matrix();
        const Eigen::VectorXd step = -Ad.ldlt().solve(g);
        std::vector<double> un(p);
        for (std::size_t j = 0; j < p; ++j) un[j] = std::clamp(u[j] + step[j], 0.0, 1.0);
        const Eigen::VectorXd en = resid(un, nullptr);
        const double cn = en.squaredNorm();
        if (cn < chi2) {
          const double rel = (chi2 - cn) / std::max(chi2, 1e-300);
          u = un;
          e = en;
          chi2 = cn;
          lambda = std::max(lambda / 3.0, 1e-9);
          accepted = true;
          if (rel < 1e-10) it = max_iter;
        } else {
          lambda *= 4.0;
        }
      }
      if (!accepted) break;
    }
    if (chi2 < best.chi2) {
      best.chi2 = chi2;
      best.u = u;
      best.iterations = it;
    }
  }
  best.params = space.from_unit(best.u, base);
  const auto m = ev.evaluate(best.params, cond);
  best.model_Pa = m;
  best.residual.resize(m.size());
  for (std::size_t i = 0; i < m.size(); ++i) best.residual[i] = (y[i] - m[i]) / se[i];
  best.jacobian = weighted_jacobian(ev, cond, se, space, best.params, &m);
  return best;
}

Identifiability identifiability(const Eigen::MatrixXd& J, double chi2, std::size_t n_points) {
  Identifiability r;
  const Eigen::Index p = J.cols();
  const std::size_t dof = n_points > std::size_t(p) ? n_points - p : 1;
  r.birge_ratio = std::max(1.0, chi2 / double(dof));
  const Eigen::MatrixXd F = J.transpose() * J;
  // pseudo-inverse through SVD so that an unidentifiable direction shows up as a huge (not NaN) variance
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(F, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::VectorXd sv = svd.singularValues();
  Eigen::VectorXd inv(sv.size());
  for (Eigen::Index i = 0; i < sv.size(); ++i) inv[i] = sv[i] > 1e-14 * sv[0] ? 1.0 / sv[i] : 1e300;
  r.covariance = svd.matrixV() * inv.asDiagonal() * svd.matrixU().transpose() * r.birge_ratio;
  r.correlation.resize(p, p);
  r.std.resize(p);
  for (Eigen::Index i = 0; i < p; ++i) r.std[i] = std::sqrt(std::max(r.covariance(i, i), 0.0));
  for (Eigen::Index i = 0; i < p; ++i)
    for (Eigen::Index j = 0; j < p; ++j)
      r.correlation(i, j) = r.covariance(i, j) / std::max(r.std[i] * r.std[j], 1e-300);
  Eigen::MatrixXd S = J;
  for (Eigen::Index j = 0; j < p; ++j) {
    const double nrm = S.col(j).norm();
    if (nrm > 0) S.col(j) /= nrm;
  }
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(S.transpose() * S);
  const double lmin = es.eigenvalues().minCoeff();
  r.collinearity_index = lmin > 1e-300 ? 1.0 / std::sqrt(lmin) : std::numeric_limits<double>::infinity();
  return r;
}

// ---------------------------------------------------------------- sensitivity
SensitivityResult factorial_sensitivity(ModelEvaluator& ev, const ParameterSet& base, const std::vector<Factor>& factors,
                                        const std::vector<TestCondition>& kpi_conditions) {
  SensitivityResult r;
  r.factors = factors;
  std::vector<std::size_t> nl;
  for (const auto& f : factors) {
    if (f.levels.size() < 2) throw std::invalid_argument("factor " + f.name + " needs >= 2 levels");
    nl.push_back(f.levels.size());
  }
  const std::size_t runs0 = ev.n_runs();
  r.runs = full_factorial(nl);
  for (const auto& run : r.runs) {
    ParameterSet p = base;
    for (std::size_t k = 0; k < factors.size(); ++k) p[factors[k].name] = factors[k].levels[run[k]];
    const auto tau = ev.evaluate(p, kpi_conditions);
    double s = 0;
    for (double t : tau) s += t;
    r.kpi.push_back(s / double(tau.size()));
  }
  r.n_dem_runs = ev.n_runs() - runs0;
  const std::size_t K = factors.size();
  auto mean_where = [&](auto pred) {
    double s = 0;
    std::size_t n = 0;
    for (std::size_t i = 0; i < r.runs.size(); ++i)
      if (pred(r.runs[i])) {
        s += r.kpi[i];
        ++n;
      }
    return n ? s / double(n) : 0.0;
  };
  r.level_means.resize(K);
  r.main_effect.resize(K);
  r.interaction.assign(K, std::vector<double>(K, 0.0));
  for (std::size_t k = 0; k < K; ++k) {
    for (std::size_t l = 0; l < nl[k]; ++l) r.level_means[k].push_back(mean_where([&](const auto& run) { return run[k] == l; }));
    r.main_effect[k] = r.level_means[k].back() - r.level_means[k].front();
  }
  for (std::size_t a = 0; a < K; ++a)
    for (std::size_t b = a + 1; b < K; ++b) {
      const std::size_t ha = nl[a] - 1, hb = nl[b] - 1;
      auto m = [&](std::size_t la, std::size_t lb) {
        return mean_where([&](const auto& run) { return run[a] == la && run[b] == lb; });
      };
      r.interaction[a][b] = r.interaction[b][a] = 0.5 * ((m(ha, hb) - m(0, hb)) - (m(ha, 0) - m(0, 0)));
    }
  r.ranking.resize(K);
  for (std::size_t k = 0; k < K; ++k) r.ranking[k] = k;
  std::stable_sort(r.ranking.begin(), r.ranking.end(),
                   [&](std::size_t a, std::size_t b) { return std::abs(r.main_effect[a]) > std::abs(r.main_effect[b]); });
  return r;
}

// ---------------------------------------------------------------- grid, contours, iso-lines
Grid evaluate_grid(ModelEvaluator& ev, const ParameterSet& base, const Factor& x, const Factor& y,
                   const std::vector<TestCondition>& conditions) {
  Grid g;
  g.x_name = x.name;
  g.y_name = y.name;
  g.x = x.levels;
  g.y = y.levels;
  g.conditions = conditions;
  g.kpi.assign(conditions.size(), Eigen::MatrixXd(g.y.size(), g.x.size()));
  const std::size_t runs0 = ev.n_runs();
  for (std::size_t iy = 0; iy < g.y.size(); ++iy)
    for (std::size_t ix = 0; ix < g.x.size(); ++ix) {
      ParameterSet p = base;
      p[x.name] = g.x[ix];
      p[y.name] = g.y[iy];
      const auto tau = ev.evaluate(p, conditions);
      for (std::size_t c = 0; c < conditions.size(); ++c) g.kpi[c](iy, ix) = tau[c];
    }
  g.n_dem_runs = ev.n_runs() - runs0;
  return g;
}

namespace {
std::size_t locate(const std::vector<double>& v, double q) {
  if (v.size() < 2) throw std::invalid_argument("grid needs >= 2 levels per axis");
  auto it = std::upper_bound(v.begin(), v.end(), q);
  std::size_t i = it == v.begin() ? 0 : std::size_t(it - v.begin()) - 1;
  return std::min(i, v.size() - 2);
}

struct CellSegment {
  std::size_t ix, iy;
  Segment s;
};

std::vector<CellSegment> march(const Eigen::MatrixXd& z, const std::vector<double>& x, const std::vector<double>& y, double L) {
  std::vector<CellSegment> out;
  for (std::size_t iy = 0; iy + 1 < y.size(); ++iy)
    for (std::size_t ix = 0; ix + 1 < x.size(); ++ix) {
      // corners counter-clockwise: 0=(ix,iy) 1=(ix+1,iy) 2=(ix+1,iy+1) 3=(ix,iy+1)
      const double v[4] = {z(iy, ix), z(iy, ix + 1), z(iy + 1, ix + 1), z(iy + 1, ix)};
      const double px[4] = {x[ix], x[ix + 1], x[ix + 1], x[ix]};
      const double py[4] = {y[iy], y[iy], y[iy + 1], y[iy + 1]};
      bool above[4];
      for (int k = 0; k < 4; ++k) above[k] = v[k] > L;
      // edge k joins corner k and k+1
      std::array<double, 2> cross[4];
      bool has[4];
      for (int k = 0; k < 4; ++k) {
        const int a = k, b = (k + 1) % 4;
        has[k] = above[a] != above[b];
        if (has[k]) {
          const double t = (L - v[a]) / (v[b] - v[a]);
          cross[k] = {px[a] + t * (px[b] - px[a]), py[a] + t * (py[b] - py[a])};
        }
      }
      std::vector<int> e;
      for (int k = 0; k < 4; ++k)
        if (has[k]) e.push_back(k);
      if (e.size() == 2) {
        out.push_back({ix, iy, {cross[e[0]], cross[e[1]]}});
      } else if (e.size() == 4) {
        const bool centre_above = 0.25 * (v[0] + v[1] + v[2] + v[3]) > L;
        if (centre_above == above[0]) {
          // corner 0 connected to the centre: cut off corners 1 and 3
          out.push_back({ix, iy, {cross[0], cross[1]}});
          out.push_back({ix, iy, {cross[2], cross[3]}});
        } else {
          out.push_back({ix, iy, {cross[3], cross[0]}});
          out.push_back({ix, iy, {cross[1], cross[2]}});
        }
      }
    }
  return out;
}

bool segment_intersection(const Segment& p, const Segment& q, std::array<double, 2>& at) {
  const double rx = p.b[0] - p.a[0], ry = p.b[1] - p.a[1], sx = q.b[0] - q.a[0], sy = q.b[1] - q.a[1];
  const double den = rx * sy - ry * sx;
  if (std::abs(den) < 1e-300) return false;
  const double qpx = q.a[0] - p.a[0], qpy = q.a[1] - p.a[1];
  const double t = (qpx * sy - qpy * sx) / den, u = (qpx * ry - qpy * rx) / den;
  const double eps = 1e-12;
  if (t < -eps || t > 1 + eps || u < -eps || u > 1 + eps) return false;
  at = {p.a[0] + t * rx, p.a[1] + t * ry};
  return true;
}
}  // namespace

std::vector<Segment> iso_line(const Eigen::MatrixXd& z, const std::vector<double>& x, const std::vector<double>& y, double level) {
  std::vector<Segment> s;
  for (const auto& c : march(z, x, y, level)) s.push_back(c.s);
  return s;
}

double bilinear(const Eigen::MatrixXd& z, const std::vector<double>& x, const std::vector<double>& y, double xq, double yq) {
  const std::size_t ix = locate(x, xq), iy = locate(y, yq);
  const double s = std::clamp((xq - x[ix]) / (x[ix + 1] - x[ix]), 0.0, 1.0);
  const double t = std::clamp((yq - y[iy]) / (y[iy + 1] - y[iy]), 0.0, 1.0);
  return (1 - s) * (1 - t) * z(iy, ix) + s * (1 - t) * z(iy, ix + 1) + s * t * z(iy + 1, ix + 1) + (1 - s) * t * z(iy + 1, ix);
}

std::vector<std::array<double, 2>> intersect_iso_lines(const std::vector<double>& x, const std::vector<double>& y,
                                                       const Eigen::MatrixXd& z1, double l1, const Eigen::MatrixXd& z2, double l2) {
  const auto s1 = march(z1, x, y, l1), s2 = march(z2, x, y, l2);
  std::vector<std::array<double, 2>> out;
  const double tol = 1e-7 * std::max(x.back() - x.front(), y.back() - y.front());
  for (const auto& a : s1)
    for (const auto& b : s2) {
      if (a.ix != b.ix || a.iy != b.iy) continue;
      std::array<double, 2> p;
      if (!segment_intersection(a.s, b.s, p)) continue;
      // Newton on the two bilinear patches of this cell (local coordinates s, t in [0,1])
      const std::size_t ix = a.ix, iy = a.iy;
      const double dx = x[ix + 1] - x[ix], dy = y[iy + 1] - y[iy];
      auto patch = [&](const Eigen::MatrixXd& z, double s, double t, double& f, double& fs, double& ft) {
        const double v0 = z(iy, ix), v1 = z(iy, ix + 1), v2 = z(iy + 1, ix + 1), v3 = z(iy + 1, ix);
        f = (1 - s) * (1 - t) * v0 + s * (1 - t) * v1 + s * t * v2 + (1 - s) * t * v3;
        fs = (1 - t) * (v1 - v0) + t * (v2 - v3);
        ft = (1 - s) * (v3 - v0) + s * (v2 - v1);
      };
      double s = (p[0] - x[ix]) / dx, t = (p[1] - y[iy]) / dy;
      bool ok = true;
      for (int it = 0; it < 30; ++it) {
        double f, fs, ft, g, gs, gt;
        patch(z1, s, t, f, fs, ft);
        patch(z2, s, t, g, gs, gt);
        f -= l1;
        g -= l2;
        const double det = fs * gt - ft * gs;
        if (std::abs(det) < 1e-300) { ok = false; break; }
        const double ds = (f * gt - ft * g) / det, dt = (fs * g - f * gs) / det;
        s -= ds;
        t -= dt;
        if (std::abs(ds) + std::abs(dt) < 1e-13) break;
      }
      if (ok && s >= -1e-9 && s <= 1 + 1e-9 && t >= -1e-9 && t <= 1 + 1e-9) p = {x[ix] + s * dx, y[iy] + t * dy};
      bool dup = false;
      for (const auto& q : out)
        if (std::abs(q[0] - p[0]) < tol && std::abs(q[1] - p[1]) < tol) dup = true;
      if (!dup) out.push_back(p);
    }
  return out;
}

std::vector<GridTimeResult> grid_intersections(const Grid& g, const std::map<double, std::vector<double>>& targets_by_time) {
  if (g.kpi.size() < 2) throw std::invalid_argument("grid_intersections: need KPIs at two conditions");
  std::vector<GridTimeResult> out;
  for (const auto& [t, targets] : targets_by_time) {
    if (targets.size() != g.conditions.size()) throw std::invalid_argument("grid_intersections: one target per grid condition");
    GridTimeResult r;
    r.consolidation_time_h = t;
    r.targets_Pa = targets;
    r.intersections = intersect_iso_lines(g.x, g.y, g.kpi[0], targets[0], g.kpi[1], targets[1]);
    out.push_back(r);
  }
  return out;
}

namespace {
std::string key_of(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}
}  // namespace

json contour_json(const Grid& g, const std::vector<GridTimeResult>& times, std::size_t selected) {
  json j;
  j["x_name"] = g.x_name;
  j["y_name"] = g.y_name;
  j["x"] = g.x;
  j["y"] = g.y;
  j["kpi_layout"] = "kpi[sigma_sh_Pa][iy][ix]: row iy = y[iy], column ix = x[ix]; values are tau_sh in Pa";
  json kpi = json::object();
  for (std::size_t c = 0; c < g.conditions.size(); ++c) {
    json rows = json::array();
    for (Eigen::Index iy = 0; iy < g.kpi[c].rows(); ++iy) {
      json row = json::array();
      for (Eigen::Index ix = 0; ix < g.kpi[c].cols(); ++ix) row.push_back(g.kpi[c](iy, ix));
      rows.push_back(row);
    }
    kpi[key_of(g.conditions[c].sigma_sh_Pa)] = rows;
  }
  j["kpi"] = kpi;
  auto time_json = [&](const GridTimeResult& r) {
    json t;
    t["consolidation_time_h"] = r.consolidation_time_h;
    json tg = json::object();
    for (std::size_t c = 0; c < g.conditions.size(); ++c) tg[key_of(g.conditions[c].sigma_sh_Pa)] = r.targets_Pa[c];
    t["targets"] = tg;
    t["intersections"] = json::array();
    for (const auto& p : r.intersections) t["intersections"].push_back({p[0], p[1]});
    t["status"] = r.intersections.empty() ? "no intersection" : "intersection";
    return t;
  };
  if (!times.empty()) {
    const auto sel = time_json(times.at(std::min(selected, times.size() - 1)));
    j["consolidation_time_h"] = sel["consolidation_time_h"];
    j["targets"] = sel["targets"];
    j["intersections"] = sel["intersections"];
    j["status"] = sel["status"];
  }
  j["by_time"] = json::array();
  for (const auto& r : times) j["by_time"].push_back(time_json(r));
  j["n_dem_runs"] = g.n_dem_runs;
  return j;
}

// ---------------------------------------------------------------- zeta and quadratic relations
QuadraticInTime fit_quadratic(const std::vector<double>& t, const std::vector<double>& y) {
  if (t.size() != y.size() || t.size() < 3) throw std::invalid_argument("fit_quadratic: need >= 3 points");
  Eigen::MatrixXd A(t.size(), 3);
  Eigen::VectorXd b(t.size());
  for (std::size_t i = 0; i < t.size(); ++i) {
    A(i, 0) = t[i] * t[i];
    A(i, 1) = t[i];
    A(i, 2) = 1;
    b[i] = y[i];
  }
  const Eigen::Vector3d c = A.colPivHouseholderQr().solve(b);
  return {c[0], c[1], c[2]};
}

double zeta_value_at_zero(double t1, double p1, double t2, double p2, double zeta) {
  auto ab = [&](double p0) {
    const auto q = fit_quadratic({0.0, t1, t2}, {p0, p1, p2});
    return std::array<double, 2>{q.a, q.b};
  };
  const auto q0 = ab(0.0), q1 = ab(1.0);
  const double a0 = q0[0], a1 = q1[0] - q0[0], b0 = q0[1], b1 = q1[1] - q0[1];
  const double den = a1 - zeta * b1;
  if (std::abs(den) < 1e-300) throw std::runtime_error("zeta extrapolation: degenerate (a and b scale alike with p0)");
  return (zeta * b0 - a0) / den;
}

ZetaRelation zeta_extrapolation(const std::vector<double>& times_h, const std::vector<std::vector<double>>& targets,
                                const std::map<std::string, std::array<double, 2>>& params, std::array<double, 2> t12) {
  ZetaRelation z;
  for (const auto& series : targets) {
    const auto q = fit_quadratic(times_h, series);
    z.zeta_per_stress.push_back(q.a / q.b);
  }
  if (z.zeta_per_stress.empty()) throw std::invalid_argument("zeta extrapolation: no target series");
  for (double v : z.zeta_per_stress) z.zeta_mean += v / double(z.zeta_per_stress.size());
  for (const auto& [name, pv] : params) {
    const double p0 = zeta_value_at_zero(t12[0], pv[0], t12[1], pv[1], z.zeta_mean);
    z.value_at_t0[name] = p0;
    z.relation[name] = fit_quadratic({0.0, t12[0], t12[1]}, {p0, pv[0], pv[1]});
  }
  return z;
}

// ---------------------------------------------------------------- results
json to_json(const CalibrationResult& r) {
  json j;
  j["method"] = r.method;
  j["effects"] = r.effects;
  j["parameters"] = json::array();
  for (const auto& p : r.parameters)
    j["parameters"].push_back({{"name", p.name}, {"value", p.value}, {"unit", p.unit}, {"std", p.std ? json(*p.std) : json(nullptr)},
                               {"posterior_mean", p.posterior_mean ? json(*p.posterior_mean) : json(nullptr)},
                               {"posterior_std", p.posterior_std ? json(*p.posterior_std) : json(nullptr)}});
  j["nrmse_before"] = r.nrmse_before;
  j["nrmse_after"] = r.nrmse_after;
  j["chi2"] = r.chi2;
  j["dof"] = r.dof;
  j["n_dem_runs"] = r.n_dem_runs;
  j["n_evaluations"] = r.n_evaluations;
  json corr = json::array();
  for (Eigen::Index i = 0; i < r.correlation.rows(); ++i) {
    json row = json::array();
    for (Eigen::Index k = 0; k < r.correlation.cols(); ++k) row.push_back(r.correlation(i, k));
    corr.push_back(row);
  }
  j["correlation"] = corr;
  j["collinearity_index"] = std::isfinite(r.collinearity_index) ? json(r.collinearity_index) : json(nullptr);
  json full = json::object();
  for (const auto& [k, v] : r.params) full[k] = v;
  j["parameter_set"] = full;
  j["definitions"] = {{"nrmse", "sqrt(mean(((measured - model)/s_i)^2)), s_i = replicate std floored (compare)"},
                      {"chi2", "sum(((measured - model)/se_i)^2), se_i = s_i/sqrt(n_i)"},
                      {"std", "Laplace (Gauss-Newton) standard deviation, inflated by max(1, chi2/dof)"},
                      {"posterior_std", "GP surrogate: std under p ~ exp(-E[chi2]/2) over the free box (packing scatter in the weights)"},
                      {"n_dem_runs", "DEM-equivalent runs: one per (parameter set, preshear/consolidation group)"}};
  if (!r.extra.is_null()) j["details"] = r.extra;
  return j;
}

namespace {
void finish_result(CalibrationResult& r, ModelEvaluator& ev, const std::vector<MeasuredPoint>& pts,
                   const ParameterSpace& space, const Eigen::MatrixXd& J, const std::vector<double>& m_after) {
  const Eigen::VectorXd y = measured_means(pts), se = standard_errors(pts);
  r.chi2 = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) r.chi2 += std::pow((y[i] - m_after[i]) / se[i], 2);
  r.dof = pts.size() > space.size() ? pts.size() - space.size() : 0;
  r.nrmse_after = nrmse(pts, m_after);
  const auto id = identifiability(J, r.chi2, pts.size());
  r.correlation = id.correlation;
  r.collinearity_index = id.collinearity_index;
  for (std::size_t j = 0; j < space.size(); ++j)
    r.parameters.push_back({space[j].name, space[j].unit, r.params.at(space[j].name), id.std[j]});
  (void)ev;
}

// The surrogate's posterior of the free parameters (CalibratedParameter::posterior_*): self-normalised importance
// sampling of p(u) ~ exp(-chi2(u)/2) on a Halton sample of the unit box, then once more on the box around the first
// pass' mean +- 6 std (a narrow posterior holds few of the first points). Moments in physical units.
void surrogate_posterior(CalibrationResult& r, const ParameterSpace& space, const std::function<double(const Eigen::VectorXd&)>& chi2) {
  const auto d = Eigen::Index(space.size());
  if (d == 0) return;
  Eigen::VectorXd lo = Eigen::VectorXd::Zero(d), hi = Eigen::VectorXd::Ones(d);
  Eigen::VectorXd mean_t, std_t;
  double ess = 0;
  for (int pass = 0; pass < 2; ++pass) {
    const auto sample = halton(4096, space.size(), 17);
    std::vector<Eigen::VectorXd> us;
    std::vector<double> f;
    for (const auto& h : sample) {
      us.push_back(lo + Eigen::Map<const Eigen::VectorXd>(h.data(), d).cwiseProduct(hi - lo));
      f.push_back(chi2(us.back()));
    }
    const double fmin = *std::min_element(f.begin(), f.end());
    double sw = 0, sw2 = 0;
    Eigen::VectorXd t1 = Eigen::VectorXd::Zero(d), t2 = t1, u1 = t1, u2 = t1;
    for (std::size_t k = 0; k < us.size(); ++k) {
      const double w = std::exp(-0.5 * (f[k] - fmin));
      Eigen::VectorXd t(d);
      for (Eigen::Index j = 0; j < d; ++j) t[j] = space.from_unit(std::size_t(j), us[k][j]);
      sw += w, sw2 += w * w;
      t1 += w * t, t2 += w * t.cwiseProduct(t);
      u1 += w * us[k], u2 += w * us[k].cwiseProduct(us[k]);
    }
    t1 /= sw, u1 /= sw;
    mean_t = t1;
    std_t = (t2 / sw - t1.cwiseProduct(t1)).cwiseMax(0.0).cwiseSqrt();
    ess = sw * sw / std::max(sw2, 1e-300);
    // at least a few Halton spacings wide: a first pass with one dominant point still gets a second look
    const Eigen::VectorXd su = (u2 / sw - u1.cwiseProduct(u1)).cwiseMax(0.0).cwiseSqrt().cwiseMax(0.02);
    lo = (u1 - 6.0 * su).cwiseMax(0.0);
    hi = (u1 + 6.0 * su).cwiseMin(1.0);
    if ((hi - lo).minCoeff() <= 0) break;
  }
  for (Eigen::Index j = 0; j < d && std::size_t(j) < r.parameters.size(); ++j) {
    r.parameters[std::size_t(j)].posterior_mean = mean_t[j];
    r.parameters[std::size_t(j)].posterior_std = std_t[j];
  }
  r.extra["posterior_effective_samples"] = ess;
}

ParameterSet starting_point(const ParameterSpace& space, const ParameterSet& base) {
  ParameterSet p = base;
  for (std::size_t j = 0; j < space.size(); ++j)
    if (!p.count(space[j].name)) p[space[j].name] = space.from_unit(j, 0.5);
  return p;
}

}  // namespace

CalibrationResult calibrate_least_squares(ModelEvaluator& ev, const std::vector<MeasuredPoint>& pts,
                                          const ParameterSpace& space, const ParameterSet& base, int n_starts) {
  const std::size_t runs0 = ev.n_runs(), calls0 = ev.n_calls();
  CalibrationResult r;
  r.method = "weighted least squares (Levenberg-Marquardt, finite differences through the evaluator)";
  const auto cond = conditions_of(pts);
  r.nrmse_before = nrmse(pts, ev.evaluate(starting_point(space, base), cond));
  const auto fit = fit_least_squares(ev, pts, space, starting_point(space, base), n_starts);
  r.params = fit.params;
  finish_result(r, ev, pts, space, fit.jacobian, fit.model_Pa);
  r.n_dem_runs = ev.n_runs() - runs0;
  r.n_evaluations = ev.n_calls() - calls0;
  return r;
}

namespace {
// A sample's position in the unit box of `space`, if it is a point of this model: every free key within its
// range, every other key of the sample equal to `base` (a key the sample lacks takes the evaluator's default,
// as it did when the sample was evaluated, so it must be absent from `base` too or equal there).
std::optional<std::vector<double>> prior_unit_point(const ParameterSpace& space, const ParameterSet& base, const GpSample& smp) {
  std::vector<double> u(space.size());
  for (std::size_t j = 0; j < space.size(); ++j) {
    const auto it = smp.params.find(space[j].name);
    if (it == smp.params.end()) return std::nullopt;
    const double uj = space.to_unit(j, it->second);
    if (!(uj >= -1e-12 && uj <= 1 + 1e-12)) return std::nullopt;
    u[j] = std::clamp(uj, 0.0, 1.0);
  }
  auto is_free = [&](const std::string& k) {
    for (const auto& q : space.specs())
      if (q.name == k) return true;
    return false;
  };
  for (const auto& [k, v] : smp.params)
    if (!is_free(k) && (!base.count(k) || base.at(k) != v)) return std::nullopt;
  for (const auto& [k, v] : base)
    if (!is_free(k) && !smp.params.count(k)) return std::nullopt;
  return u;
}
}  // namespace

CalibrationResult calibrate_gp(ModelEvaluator& ev, const std::vector<MeasuredPoint>& pts, const ParameterSpace& space,
                               const ParameterSet& base_in, const GpCalibrationOptions& opt) {
  const std::size_t runs0 = ev.n_runs(), calls0 = ev.n_calls();
  const ParameterSet base = starting_point(space, base_in);
  const auto cond = conditions_of(pts);
  const Eigen::VectorXd y = measured_means(pts), se = standard_errors(pts);
  const std::size_t d = space.size(), m = pts.size();
  CalibrationResult r;
  r.method = "gp_surrogate_ei (Matern 5/2 ARD GP per point, expected improvement on the weighted misfit)";
  r.nrmse_before = nrmse(pts, ev.evaluate(base, cond));

  std::vector<Eigen::VectorXd> X;
  std::vector<std::vector<double>> Y;
  std::vector<double> misfit;
  json history = json::array();
  auto record = [&](const Eigen::VectorXd& u, const std::vector<double>& out, const char* why) {
    double f = 0;
    for (std::size_t i = 0; i < m; ++i) f += std::pow((out[i] - y[i]) / se[i], 2);
    X.push_back(u);
    Y.push_back(out);
    misfit.push_back(f);
    json h = {{"step", why}, {"chi2", f}};
    for (std::size_t j = 0; j < d; ++j) h[space[j].name] = space.from_unit(j, u[j]);
    history.push_back(h);
  };
  // An evaluation the model flags (Evaluation::excluded, e.g. a DEM preshear that did not settle) is kept out
  // of the surrogate and of r.samples, listed with its reason, and the acquisition keeps kExcludedRadius (unit
  // box) away from it, so that the same unusable point is not proposed again.
  constexpr double kExcludedRadius = 0.05;
  std::vector<Eigen::VectorXd> excluded_u;
  json excluded = json::array();
  auto run = [&](const Eigen::VectorXd& u, const char* why) {
    std::vector<double> uv(u.data(), u.data() + u.size());
    const ParameterSet p = space.from_unit(uv, base);
    const Evaluation e = ev.evaluate_full(p, cond);
    if (const std::string reason = e.exclusion(); !reason.empty()) {
      json h = {{"step", why}, {"excluded", reason}};
      for (std::size_t j = 0; j < d; ++j) h[space[j].name] = space.from_unit(j, u[j]);
      history.push_back(h);
      excluded.push_back(h);
      excluded_u.push_back(u);
      return;
    }
    r.samples.push_back({p, e.tau_sh_Pa});
    record(u, e.tau_sh_Pa, why);
  };
  auto near_excluded = [&](const Eigen::VectorXd& u) {
    for (const auto& x : excluded_u)
      if ((x - u).norm() < kExcludedRadius) return true;
    return false;
  };
  // earlier evaluations of the same model at these conditions (e.g. the fit without an effect, whose points lie
  // on the effect-off face of this box): they cost nothing and anchor the surrogate there
  std::size_t n_prior = 0;
  for (const auto& smp : opt.prior) {
    const auto u = prior_unit_point(space, base, smp);
    if (!u || smp.tau_sh_Pa.size() != m) continue;
    record(Eigen::Map<const Eigen::VectorXd>(u->data(), Eigen::Index(d)), smp.tau_sh_Pa, "earlier evaluation");
    ++n_prior;
  }
  const std::size_t n0 = opt.n_initial ? opt.n_initial : 2 * d + 1;
  if (opt.evaluate_start) {
    // the caller's starting point (e.g. the fit without an effect, plus the effect at its on-value) as the
    // first design point: a noisy model rarely finds a narrow optimum from a space-filling design alone
    const auto u0 = space.to_unit(base);
    run(Eigen::Map<const Eigen::VectorXd>(u0.data(), Eigen::Index(d)).cwiseMax(0.0).cwiseMin(1.0), "start");
  }
  // the space-filling design tops the earlier evaluations up to n0 (at least d + 1 new points)
  const std::size_t n_new = std::max(d + 1, n0 > n_prior ? n0 - n_prior : std::size_t{0});
  for (const auto& h : halton(n_new, d, 1)) run(Eigen::Map<const Eigen::VectorXd>(h.data(), Eigen::Index(d)), "initial");
  // Excluded evaluations (e.g. replays whose preshear did not settle in part of the box) can leave the design too
  // thin for a surrogate: the space-filling sequence goes on, within the budget, until d + 1 evaluations are usable.
  for (std::size_t k = n_new; X.size() < d + 1 && ev.n_calls() - calls0 < opt.max_evaluations; ++k) {
    const auto h = halton(1, d, 1 + k).front();
    run(Eigen::Map<const Eigen::VectorXd>(h.data(), Eigen::Index(d)), "initial (after exclusions)");
  }

  std::vector<GaussianProcess> gps(m);
  auto require_samples = [&] {
    if (X.size() >= 2) return;
    throw std::runtime_error("calibrate: " + std::to_string(excluded.size()) + " of " +
                             std::to_string(excluded.size() + X.size()) + " evaluations were excluded (first: " +
                             (excluded.empty() ? std::string("none") : excluded.front()["excluded"].get<std::string>()) +
                             "), too few left for the surrogate; narrow the free ranges or lengthen the preshear");
  };
  auto fit_gps = [&](std::uint64_t seed) {
    require_samples();
    Eigen::MatrixXd Xm(X.size(), d);
    for (std::size_t k = 0; k < X.size(); ++k) Xm.row(k) = X[k].transpose();
    for (std::size_t i = 0; i < m; ++i) {
      Eigen::VectorXd yi(X.size());
      for (std::size_t k = 0; k < X.size(); ++k) yi[k] = Y[k][i];
      gps[i].fit(Xm, yi, seed + i, opt.gp_restarts);
    }
  };
  auto moments = [&](const Eigen::VectorXd& u, double& mean, double& var) {
    mean = var = 0;
    for (std::size_t i = 0; i < m; ++i) {
      double v;
      const double mu = gps[i].predict(u, &v);
      const double dd = (mu - y[i]) / se[i], vv = v / (se[i] * se[i]);
      mean += dd * dd + vv;
      var += 2 * vv * vv + 4 * dd * dd * vv;
    }
  };
  auto inside = [](Eigen::VectorXd u) { return u.cwiseMax(0.0).cwiseMin(1.0).eval(); };
  auto expected_improvement = [&](const Eigen::VectorXd& u, double fbest) {
    double mean, var;
    moments(inside(u), mean, var);
    const double sd = std::sqrt(std::max(var, 1e-300));
    const double z = (fbest - mean) / sd;
    const double Phi = 0.5 * std::erfc(-z / std::sqrt(2.0)), phi = std::exp(-0.5 * z * z) / std::sqrt(2 * std::numbers::pi);
    return (fbest - mean) * Phi + sd * phi;
  };
  // "Best" is judged by the posterior-mean misfit at the evaluated points, not by the observed one (noisy EI,
  // Picheny et al. 2013 "plug-in"): a chaotic DEM replay has lucky draws, whose observed misfit the GP nugget
  // smooths out. For a smooth model the nugget is tiny and both choices agree.
  auto posterior_best = [&]() {
    std::size_t kb = 0;
    double fb = std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < X.size(); ++k) {
      double a, b;
      moments(X[k], a, b);
      if (a < fb) fb = a, kb = k;
    }
    return std::make_pair(kb, fb);
  };
  const auto candidates = halton(opt.n_candidates, d, 7919);
  std::size_t iter = 0;
  while (ev.n_calls() - calls0 < opt.max_evaluations) {
    fit_gps(opt.seed + 1000 * iter++);
    const double fbest = posterior_best().second;
    // acquisition: best Halton candidate, polished by Nelder-Mead (negated EI, clamped to the box)
    Eigen::VectorXd ubest;
    double eibest = -1;
    for (const auto& c : candidates) {
      Eigen::VectorXd u = Eigen::Map<const Eigen::VectorXd>(c.data(), Eigen::Index(d));
      if (near_excluded(u)) continue;
      const double ei = expected_improvement(u, fbest);
      if (ei > eibest) { eibest = ei; ubest = u; }
    }
    if (ubest.size() == 0) break;  // every candidate next to an excluded point
    const Eigen::VectorXd lo = Eigen::VectorXd::Zero(Eigen::Index(d)), hi = Eigen::VectorXd::Ones(Eigen::Index(d));
    BoundedOptions bo;
    bo.max_evaluations = 200;
    bo.initial_step = 0.02;
    const auto nm = minimise_bounded([&](const Eigen::VectorXd& u) { return -expected_improvement(u, fbest); }, ubest, lo, hi, bo);
    if (-nm.f > eibest && !near_excluded(inside(nm.x))) { eibest = -nm.f; ubest = inside(nm.x); }
    if (eibest < opt.ei_tolerance) {
      // exploit: the minimiser of the posterior-mean misfit, started from the best evaluated point
      const std::size_t kb = posterior_best().first;
      bo.max_evaluations = 400;
      const auto mm = minimise_bounded([&](const Eigen::VectorXd& u) { double a, b; moments(u, a, b); return a; }, X[kb], lo, hi, bo);
      const Eigen::VectorXd um = inside(mm.x);
      double dmin = 1e300;
      for (const auto& xk : X) dmin = std::min(dmin, (xk - um).norm());
      if (dmin < 1e-3 || near_excluded(um)) break;
      run(um, "posterior-mean optimum");
      continue;
    }
    run(ubest, "expected improvement");
  }
  fit_gps(opt.seed + 999999);
  const std::size_t kb = posterior_best().first;
  std::vector<double> ub(X[kb].data(), X[kb].data() + d);
  r.params = space.from_unit(ub, base);
  // Jacobian from the surrogate mean (no extra runs): d(m/se)/d(theta) physical units
  Eigen::MatrixXd J(m, d);
  for (std::size_t j = 0; j < d; ++j) {
    Eigen::VectorXd up = X[kb], dn = X[kb];
    const double h = 1e-3;
    up[j] = std::min(1.0, up[j] + h);
    dn[j] = std::max(0.0, dn[j] - h);
    const double dtheta = space.from_unit(j, up[j]) - space.from_unit(j, dn[j]);
    for (std::size_t i = 0; i < m; ++i) J(i, j) = (gps[i].predict(up) - gps[i].predict(dn)) / dtheta / se[i];
  }
  finish_result(r, ev, pts, space, J, Y[kb]);
  surrogate_posterior(r, space, [&](const Eigen::VectorXd& u) { double a, b; moments(u, a, b); return a; });
  r.n_dem_runs = ev.n_runs() - runs0;
  r.n_evaluations = ev.n_calls() - calls0;
  r.extra["history"] = history;
  r.extra["excluded_evaluations"] = excluded;
  r.extra["jacobian_source"] = "GP posterior mean (central differences, no extra runs)";
  return r;
}

}  // namespace rstdem::pipeline
