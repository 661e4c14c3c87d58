#include "demcal/diagnosis/statistics.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <random>
#include <string>

#include "demcal/diagnosis/distributions.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"

namespace demcal::diagnosis {

namespace {

void validate_options(const GapOptions& o) {
  if (!(o.alpha > 0.0 && o.alpha < 1.0))
    throw InputError("alpha must be in (0, 1), got " + fmt_g(o.alpha));
  if (!(o.absolute_below >= 0.0) || !std::isfinite(o.absolute_below))
    throw InputError("absolute_below must be finite and >= 0, got " + fmt_g(o.absolute_below));
}

// d_ki of Eq. 1 for every observation (empty without input predictions).
std::vector<std::vector<double>> input_deviations(const std::vector<Observation>& observations,
                                                  const GapOptions& options) {
  std::vector<std::vector<double>> d(observations.size());
  for (std::size_t i = 0; i < observations.size(); ++i) {
    const std::vector<double>& p = observations[i].input_predictions;
    if (p.empty()) continue;
    const double mean = std::accumulate(p.begin(), p.end(), 0.0) / static_cast<double>(p.size());
    const double s = error_scale(observations[i], options);
    for (double v : p)
      d[i].push_back((v - mean) / s);
  }
  return d;
}

} // namespace

double error_scale(const Observation& o, const GapOptions& options) {
  const double d = std::abs(o.measured);
  return d > options.absolute_below ? d : 1.0;
}

double relative_error(const Observation& o, const GapOptions& options) {
  return (o.predicted - o.measured) / error_scale(o, options);
}

Eigen::MatrixXd relative_covariance(const std::vector<Observation>& observations,
                                    const GapOptions& options) {
  const auto n = static_cast<Eigen::Index>(observations.size());
  const std::vector<std::vector<double>> d = input_deviations(observations, options);
  Eigen::MatrixXd c = Eigen::MatrixXd::Zero(n, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto ui = static_cast<std::size_t>(i);
    const Observation& oi = observations[ui];
    const double si = error_scale(oi, options);
    // Diagonal: all four components (Eq. 1 with i = j).
    c(i, i) = (oi.u_meas * oi.u_meas + oi.u_seed * oi.u_seed + oi.u_input * oi.u_input +
               oi.u_num * oi.u_num) /
              (si * si);
    if (oi.block.empty()) continue;
    for (Eigen::Index j = 0; j < i; ++j) {
      const auto uj = static_cast<std::size_t>(j);
      const Observation& oj = observations[uj];
      if (oj.block != oi.block) continue;
      const double sj = error_scale(oj, options);
      double input = 0.0;
      if (!d[ui].empty() && !d[uj].empty()) {
        DEMCAL_ASSERT(d[ui].size() == d[uj].size(),
                      "observations of block \"" + oi.block +
                          "\" with input predictions of different counts (validate first)");
        for (std::size_t k = 0; k < d[ui].size(); ++k)
          input += d[ui][k] * d[uj][k];
        input /= static_cast<double>(d[ui].size() - 1);
      } else {
        input = oi.u_input * oj.u_input / (si * sj);
      }
      const double v = input + oi.u_num * oj.u_num / (si * sj);
      c(i, j) = v;
      c(j, i) = v;
    }
  }
  return c;
}

GroupGap group_gap(const std::vector<Observation>& observations, const Group& group,
                   const GapOptions& options) {
  DEMCAL_ASSERT(!group.members.empty(), "group \"" + group.name + "\" has no members");
  const double n = static_cast<double>(group.members.size());
  double sum_e = 0.0, independent = 0.0, unblocked = 0.0;
  // Per block, the sums over the group's members of a_i (or of d_ki, per set k) and of b_i
  // (Eq. 2); std::map keeps the sum order fixed.
  struct BlockSums {
    double a = 0.0, b = 0.0;
    std::vector<double> d; // per set k
  };
  std::map<std::string, BlockSums> blocks;
  for (std::size_t m : group.members) {
    DEMCAL_ASSERT(m < observations.size(), "group \"" + group.name + "\" names a missing member");
    const Observation& o = observations[m];
    const double s = error_scale(o, options);
    sum_e += relative_error(o, options);
    independent += (o.u_meas * o.u_meas + o.u_seed * o.u_seed) / (s * s);
    const double a = o.u_input / s, b = o.u_num / s;
    if (o.block.empty()) {
      // A block of its own: its correlated parts add in quadrature like independent ones.
      unblocked += a * a + b * b;
      continue;
    }
    BlockSums& sums = blocks[o.block];
    sums.b += b;
    const std::vector<double>& p = o.input_predictions;
    if (p.empty()) {
      sums.a += a;
      continue;
    }
    if (sums.d.empty()) sums.d.assign(p.size(), 0.0);
    DEMCAL_ASSERT(sums.d.size() == p.size(),
                  "observations of block \"" + o.block +
                      "\" with input predictions of different counts (validate first)");
    const double mean = std::accumulate(p.begin(), p.end(), 0.0) / static_cast<double>(p.size());
    for (std::size_t k = 0; k < p.size(); ++k)
      sums.d[k] += (p[k] - mean) / s;
  }
  double correlated = 0.0;
  for (const auto& [name, sums] : blocks) {
    correlated += sums.a * sums.a + sums.b * sums.b;
    if (sums.d.size() >= 2) {
      double ss = 0.0;
      for (double dk : sums.d)
        ss += dk * dk;
      correlated += ss / static_cast<double>(sums.d.size() - 1);
    }
  }
  GroupGap g;
  g.group = group.name;
  g.n = group.members.size();
  g.gap = sum_e / n;
  g.u_val = std::sqrt(independent + unblocked + correlated) / n;
  DEMCAL_ASSERT(g.u_val > 0.0, "group \"" + group.name + "\" has u_val = 0 (validate first)");
  g.z = g.gap / g.u_val;
  g.p = normal_two_sided_p(g.z);
  g.p_holm = g.p;
  return g;
}

GlobalTest global_test(const std::vector<Observation>& observations, const GapOptions& options) {
  DEMCAL_ASSERT(!observations.empty(), "global test of no observations");
  const Eigen::MatrixXd c = relative_covariance(observations, options);
  Eigen::VectorXd e(c.rows());
  for (Eigen::Index i = 0; i < e.size(); ++i)
    e(i) = relative_error(observations[static_cast<std::size_t>(i)], options);
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(c);
  // C is positive semi-definite by construction (Eq. 1); it is singular when the pivots of its
  // LDLT reach rounding level, and then C^-1 would amplify rounding into the statistic.
  const double largest = c.diagonal().maxCoeff();
  const double smallest_pivot = ldlt.info() == Eigen::Success ? ldlt.vectorD().minCoeff() : 0.0;
  if (!(smallest_pivot > 1e-12 * largest))
    throw InvariantError(
        "the covariance of the relative errors is singular (smallest LDLT pivot " +
        fmt_g(smallest_pivot, 3) + " against a largest variance " + fmt_g(largest, 3) +
        "): observations of one block without u_meas or u_seed have proportional u_input and "
        "u_num; give each an independent uncertainty");
  GlobalTest t;
  t.chi2 = e.dot(ldlt.solve(e));
  t.dof = static_cast<int>(observations.size());
  t.p = chi2_survival(t.chi2, static_cast<double>(t.dof));
  // Eq. 3b: each block's rows of C and e, factorised alone (a principal submatrix of a positive
  // definite C is positive definite).
  std::vector<std::string> names;
  std::map<std::string, std::vector<Eigen::Index>> rows;
  for (Eigen::Index i = 0; i < e.size(); ++i) {
    const Observation& o = observations[static_cast<std::size_t>(i)];
    const std::string name = o.block.empty() ? o.id : o.block;
    auto [it, fresh] = rows.try_emplace(name);
    if (fresh) names.push_back(name);
    it->second.push_back(i);
  }
  for (const std::string& name : names) {
    const std::vector<Eigen::Index>& r = rows.at(name);
    const auto nb = static_cast<Eigen::Index>(r.size());
    Eigen::MatrixXd cb(nb, nb);
    Eigen::VectorXd eb(nb);
    for (Eigen::Index a = 0; a < nb; ++a) {
      eb(a) = e(r[static_cast<std::size_t>(a)]);
      for (Eigen::Index b = 0; b < nb; ++b)
        cb(a, b) = c(r[static_cast<std::size_t>(a)], r[static_cast<std::size_t>(b)]);
    }
    BlockTest bt;
    bt.block = name;
    bt.chi2 = eb.dot(Eigen::LDLT<Eigen::MatrixXd>(cb).solve(eb));
    bt.dof = static_cast<int>(nb);
    bt.p = chi2_survival(bt.chi2, static_cast<double>(bt.dof));
    bt.p_holm = bt.p;
    t.blocks.push_back(std::move(bt));
  }
  return t;
}

namespace {

bool estimated(double u, double dof) {
  return u > 0.0 && std::isfinite(dof);
}

// One observation's estimated uncertainty redrawn from its sampling distribution: u^2 chi2_nu / nu.
double redraw(double u, double dof, std::mt19937_64& rng) {
  if (!estimated(u, dof)) return u;
  const int nu = static_cast<int>(dof);
  return u * std::sqrt(chi2_deviate(rng, nu) / static_cast<double>(nu));
}

} // namespace

bool has_estimated_components(const std::vector<Observation>& observations) {
  return std::any_of(observations.begin(), observations.end(), [](const Observation& o) {
    return estimated(o.u_meas, o.dof_meas) || estimated(o.u_seed, o.dof_seed) ||
           estimated(o.u_input, o.dof_input);
  });
}

std::string reference_text(const std::vector<Observation>& observations,
                           const GapOptions& options) {
  if (!has_estimated_components(observations))
    return "chi-square and normal distributions (every uncertainty known)";
  return "parametric bootstrap of " + std::to_string(options.null_draws) +
         " draws (estimated uncertainties, Eq. 3c)";
}

void bootstrap_p_values(const std::vector<Observation>& observations,
                        const std::vector<Group>& groups, const GapOptions& options,
                        std::vector<GroupGap>& gaps, GlobalTest* global) {
  DEMCAL_ASSERT(gaps.size() == groups.size(), "bootstrap p-values of groups without their gaps");
  if (!has_estimated_components(observations)) return;
  if (options.null_draws < 100)
    throw InputError("null_draws must be >= 100, got " + std::to_string(options.null_draws));
  // The blocks (an unblocked observation is its own), in the order of their first observations
  // as in global_test; C is block-diagonal, so everything is computed block by block.
  std::vector<std::string> names;
  std::map<std::string, std::size_t> index;
  std::vector<std::vector<std::size_t>> rows;
  std::vector<std::pair<std::size_t, std::size_t>> where(observations.size()); // block, row
  for (std::size_t i = 0; i < observations.size(); ++i) {
    const Observation& o = observations[i];
    const std::string name = o.block.empty() ? o.id : o.block;
    auto [it, fresh] = index.try_emplace(name, names.size());
    if (fresh) {
      names.push_back(name);
      rows.emplace_back();
    }
    where[i] = {it->second, rows[it->second].size()};
    rows[it->second].push_back(i);
  }
  const std::size_t nb = names.size();
  DEMCAL_ASSERT(!global || global->blocks.size() == nb, "a global test of other blocks");
  std::vector<std::vector<Observation>> blocks(nb);
  std::vector<Eigen::MatrixXd> lower(nb);
  for (std::size_t b = 0; b < nb; ++b) {
    for (std::size_t i : rows[b])
      blocks[b].push_back(observations[i]);
    const Eigen::LLT<Eigen::MatrixXd> llt(relative_covariance(blocks[b], options));
    if (llt.info() != Eigen::Success)
      throw InvariantError("the covariance of block \"" + names[b] +
                           "\" is not positive definite (run global_test first)");
    lower[b] = llt.matrixL();
  }
  // Each group's members as (block, row).
  std::vector<std::vector<std::pair<std::size_t, std::size_t>>> members(groups.size());
  for (std::size_t g = 0; g < groups.size(); ++g)
    for (std::size_t m : groups[g].members)
      members[g].push_back(where.at(m));
  std::size_t exceed_global = 0;
  std::vector<std::size_t> exceed_block(nb, 0), exceed_group(groups.size(), 0);
  std::mt19937_64 rng(options.null_seed);
  std::vector<Eigen::VectorXd> e(nb);
  std::vector<Eigen::MatrixXd> c(nb);
  // The drawn observations, allocated once: a draw rewrites only their uncertainties.
  std::vector<std::vector<Observation>> drawn = blocks;
  for (std::size_t draw = 0; draw < options.null_draws; ++draw) {
    double chi2 = 0.0;
    for (std::size_t b = 0; b < nb; ++b) {
      std::vector<Observation>& star = drawn[b];
      // e* ~ N(0, C_b).
      Eigen::VectorXd z(static_cast<Eigen::Index>(star.size()));
      for (Eigen::Index i = 0; i < z.size(); ++i)
        z(i) = standard_normal(rng);
      e[b] = lower[b] * z;
      // u_input: with the sets' predictions, K new sets from N(P_mean, A) (xi shared by the
      // block: one draw is one set for every member); without, one chi2 factor per block.
      std::vector<double> xi;
      double factor = -1.0;
      for (std::size_t i = 0; i < star.size(); ++i) {
        const Observation& from = blocks[b][i];
        Observation& o = star[i];
        o.u_meas = redraw(from.u_meas, from.dof_meas, rng);
        o.u_seed = redraw(from.u_seed, from.dof_seed, rng);
        if (!estimated(from.u_input, from.dof_input)) continue;
        const std::size_t k_sets = from.input_predictions.size();
        if (k_sets >= 2) {
          if (xi.empty())
            for (std::size_t q = 0; q < k_sets * k_sets; ++q)
              xi.push_back(standard_normal(rng));
          DEMCAL_ASSERT(xi.size() == k_sets * k_sets,
                        "block \"" + names[b] + "\" with input predictions of different counts");
          const double mean =
              std::accumulate(from.input_predictions.begin(), from.input_predictions.end(), 0.0) /
              static_cast<double>(k_sets);
          std::vector<double> fresh(k_sets, mean);
          for (std::size_t k = 0; k < k_sets; ++k)
            for (std::size_t j = 0; j < k_sets; ++j)
              fresh[k] += (from.input_predictions[j] - mean) * xi[k * k_sets + j] /
                          std::sqrt(static_cast<double>(k_sets - 1));
          set_input_predictions(o, std::move(fresh));
        } else {
          if (factor < 0.0) {
            const int k = static_cast<int>(o.dof_input);
            factor = std::sqrt(chi2_deviate(rng, k) / static_cast<double>(k));
          }
          o.u_input = from.u_input * factor;
        }
      }
      c[b] = relative_covariance(star, options);
      const double chi2_b = e[b].dot(Eigen::LDLT<Eigen::MatrixXd>(c[b]).solve(e[b]));
      chi2 += chi2_b;
      if (global && chi2_b >= global->blocks[b].chi2) ++exceed_block[b];
    }
    if (global && chi2 >= global->chi2) ++exceed_global;
    for (std::size_t g = 0; g < groups.size(); ++g) {
      double sum = 0.0, var = 0.0;
      for (const auto& [b, r] : members[g]) {
        sum += e[b](static_cast<Eigen::Index>(r));
        for (const auto& [b2, r2] : members[g])
          if (b2 == b) var += c[b](static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(r2));
      }
      // z* = (w^T e*) / sqrt(w^T C* w) with w = 1/n: the 1/n cancels.
      if (std::abs(sum) >= std::abs(gaps[g].z) * std::sqrt(var)) ++exceed_group[g];
    }
  }
  const double m1 = static_cast<double>(options.null_draws) + 1.0;
  for (std::size_t g = 0; g < groups.size(); ++g)
    gaps[g].p = (1.0 + static_cast<double>(exceed_group[g])) / m1;
  if (global) {
    global->p = (1.0 + static_cast<double>(exceed_global)) / m1;
    for (std::size_t b = 0; b < nb; ++b)
      global->blocks[b].p = (1.0 + static_cast<double>(exceed_block[b])) / m1;
  }
}

std::vector<double> holm_adjust(const std::vector<double>& p) {
  const std::size_t m = p.size();
  std::vector<std::size_t> order(m);
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return p[a] < p[b]; });
  std::vector<double> adjusted(m);
  double running = 0.0;
  for (std::size_t rank = 0; rank < m; ++rank) {
    const double pi = p[order[rank]];
    DEMCAL_ASSERT(pi >= 0.0 && pi <= 1.0, "a p-value outside [0, 1]: " + fmt_g(pi));
    // The running maximum makes the adjusted values monotone in the raw ones (step-down).
    running = std::max(running, std::min(1.0, static_cast<double>(m - rank) * pi));
    adjusted[order[rank]] = running;
  }
  return adjusted;
}

GapSummary compute_gap(const std::vector<Observation>& observations,
                       const std::vector<Group>& groups, const GapOptions& options) {
  validate_options(options);
  validate_observations(observations);
  if (observations.empty()) throw InputError("no observations to compare");
  GapSummary s;
  s.alpha = options.alpha;
  GlobalTest t = global_test(observations, options);
  for (const Group& g : groups)
    s.groups.push_back(group_gap(observations, g, options));
  bootstrap_p_values(observations, groups, options, s.groups, &t);
  s.reference = reference_text(observations, options);
  s.chi2 = t.chi2;
  s.dof = t.dof;
  s.p_global = t.p;
  s.significant_global = t.p < options.alpha;
  std::vector<double> p;
  for (const GroupGap& g : s.groups)
    p.push_back(g.p);
  const std::vector<double> adjusted = holm_adjust(p);
  for (std::size_t i = 0; i < s.groups.size(); ++i) {
    s.groups[i].p_holm = adjusted[i];
    s.groups[i].significant = adjusted[i] < options.alpha;
  }
  s.blocks = t.blocks;
  std::vector<double> pb;
  for (const BlockTest& b : s.blocks)
    pb.push_back(b.p);
  const std::vector<double> block_adjusted = holm_adjust(pb);
  for (std::size_t i = 0; i < s.blocks.size(); ++i) {
    s.blocks[i].p_holm = block_adjusted[i];
    s.blocks[i].significant = block_adjusted[i] < options.alpha;
  }
  s.verdict = s.significant_global ? "not_explained" : "no_significant_gap";
  return s;
}

nlohmann::json to_json(const GroupGap& g) {
  return {{"group", g.group}, {"n", g.n}, {"gap", g.gap},       {"u_val", g.u_val},
          {"z", g.z},         {"p", g.p}, {"p_holm", g.p_holm}, {"significant", g.significant}};
}

nlohmann::json to_json(const BlockTest& b) {
  return {{"block", b.block}, {"chi2", b.chi2},     {"dof", b.dof},
          {"p", b.p},         {"p_holm", b.p_holm}, {"significant", b.significant}};
}

nlohmann::json to_json(const GapSummary& s) {
  nlohmann::json groups = nlohmann::json::array();
  for (const GroupGap& g : s.groups)
    groups.push_back(to_json(g));
  nlohmann::json blocks = nlohmann::json::array();
  for (const BlockTest& b : s.blocks)
    blocks.push_back(to_json(b));
  return {{"alpha", s.alpha},
          {"chi2", s.chi2},
          {"dof", s.dof},
          {"p_global", s.p_global},
          {"significant_global", s.significant_global},
          {"verdict", s.verdict},
          {"reference", s.reference},
          {"groups", groups},
          {"blocks", blocks}};
}

double replica_sd(const std::vector<double>& values) {
  if (values.size() < 2)
    throw InputError("a standard deviation needs at least 2 values, got " +
                     std::to_string(values.size()));
  const double n = static_cast<double>(values.size());
  const double mean = std::accumulate(values.begin(), values.end(), 0.0) / n;
  double ss = 0.0;
  for (double v : values) {
    if (!std::isfinite(v)) throw InputError("a standard deviation of a non-finite value");
    ss += (v - mean) * (v - mean);
  }
  return std::sqrt(ss / (n - 1.0));
}

double measurement_u(const std::vector<double>& repeats) {
  return replica_sd(repeats) / std::sqrt(static_cast<double>(repeats.size()));
}

InToleranceSample in_tolerance_sample(const std::function<double(const Eigen::VectorXd&)>& f,
                                      const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                                      double tolerance, std::size_t n_wanted, std::uint64_t seed,
                                      std::size_t max_tries) {
  DEMCAL_ASSERT(lo.size() == hi.size(), "box bounds of different sizes");
  DEMCAL_ASSERT((lo.array() <= hi.array()).all(), "box bounds with lo > hi");
  std::mt19937_64 rng(seed);
  InToleranceSample out;
  Eigen::VectorXd x(lo.size());
  while (out.points.size() < n_wanted && out.tries < max_tries) {
    for (Eigen::Index j = 0; j < x.size(); ++j)
      x(j) = lo(j) + (hi(j) - lo(j)) * uniform01(rng);
    ++out.tries;
    const double err = f(x);
    if (err <= tolerance) {
      out.points.push_back(x);
      out.errors.push_back(err);
    }
  }
  if (out.tries > 0)
    out.acceptance_rate = static_cast<double>(out.points.size()) / static_cast<double>(out.tries);
  return out;
}

} // namespace demcal::diagnosis
