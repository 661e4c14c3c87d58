#include "demcal/diagnosis/effect_search.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

#include "demcal/util/error.hpp"

namespace demcal::diagnosis {

namespace {

/// u_i of Eq. 8; an observation without any uncertainty weighs as one with 0.1 % of |D|.
double weight_scale(const Observation& o) {
  const double u = std::sqrt(o.u_meas * o.u_meas + o.u_seed * o.u_seed + o.u_input * o.u_input +
                             o.u_num * o.u_num);
  return diagnosis::weight_scale(u, o.measured);
}

/// One effect of a fitted set: its surrogate and its coded parameters.
struct Term {
  const StarSurrogate* surrogate = nullptr;
  std::vector<double> t;
};

double prediction(const std::vector<Observation>& obs, std::size_t i,
                  const std::vector<Term>& terms) {
  double s = obs[i].predicted;
  for (const Term& term : terms)
    if (term.surrogate->defined(i)) s += term.surrogate->delta(i, term.t);
  return s;
}

/// Eq. 8's sum over `indices`.
double objective(const std::vector<Observation>& obs, const std::vector<std::size_t>& indices,
                 const std::vector<Term>& terms) {
  double sum = 0.0;
  for (std::size_t i : indices) {
    const double r = (prediction(obs, i, terms) - obs[i].measured) / weight_scale(obs[i]);
    sum += r * r;
  }
  return sum;
}

/// Every point of a grid of `n` values per axis over [lo_j, hi_j], in lexicographic order.
template <class F>
void for_each_grid_point(const std::vector<double>& lo, const std::vector<double>& hi, int n,
                         F&& f) {
  const std::size_t k = lo.size();
  std::vector<int> idx(k, 0);
  std::vector<double> t(k);
  for (;;) {
    for (std::size_t j = 0; j < k; ++j)
      t[j] = n == 1 ? 0.5 * (lo[j] + hi[j]) : lo[j] + (hi[j] - lo[j]) * idx[j] / (n - 1);
    f(t);
    std::size_t j = 0;
    while (j < k && ++idx[j] == n)
      idx[j++] = 0;
    if (j == k) return;
  }
}

/// Fits term `which` of `terms` (the others fixed) by the grid search of Eq. 8: the coarse grid,
/// then three finer grids of 5 values per axis around the best, each half as wide.
void fit_term(const std::vector<Observation>& obs, const std::vector<std::size_t>& indices,
              std::vector<Term>& terms, std::size_t which, int grid) {
  Term& term = terms[which];
  const std::size_t k = term.surrogate->parameters();
  std::vector<double> best = term.t;
  double best_value = objective(obs, indices, terms);
  auto search = [&](const std::vector<double>& lo, const std::vector<double>& hi, int n) {
    for_each_grid_point(lo, hi, n, [&](const std::vector<double>& t) {
      term.t = t;
      const double v = objective(obs, indices, terms);
      // Strictly better only: the first point of the lexicographic order wins a tie, so the
      // result does not depend on anything but the data.
      if (v < best_value) {
        best_value = v;
        best = t;
      }
    });
  };
  search(std::vector<double>(k, -1.0), std::vector<double>(k, 1.0), grid);
  double half = 2.0 / (grid - 1);
  for (int round = 0; round < 3; ++round) {
    std::vector<double> lo(k), hi(k);
    for (std::size_t j = 0; j < k; ++j) {
      lo[j] = std::max(-1.0, best[j] - half);
      hi[j] = std::min(1.0, best[j] + half);
    }
    search(lo, hi, 5);
    half *= 0.5;
  }
  term.t = best;
}

/// Fits every term jointly: each alone from the centre first, then coordinate descent over the
/// terms (three sweeps; one term needs none).
void fit_terms(const std::vector<Observation>& obs, const std::vector<std::size_t>& indices,
               std::vector<Term>& terms, int grid) {
  for (Term& term : terms)
    term.t.assign(term.surrogate->parameters(), 0.0);
  const int sweeps = terms.size() == 1 ? 1 : 3;
  for (int s = 0; s < sweeps; ++s)
    for (std::size_t e = 0; e < terms.size(); ++e)
      fit_term(obs, indices, terms, e, grid);
}

std::vector<std::size_t> merged(std::vector<std::size_t> a, const std::vector<std::size_t>& b) {
  a.insert(a.end(), b.begin(), b.end());
  std::sort(a.begin(), a.end());
  a.erase(std::unique(a.begin(), a.end()), a.end());
  return a;
}

/// The observations with the terms' predictions in place of S.
std::vector<Observation> with_terms(const std::vector<Observation>& obs,
                                    const std::vector<Term>& terms) {
  std::vector<Observation> out = obs;
  for (std::size_t i = 0; i < obs.size(); ++i)
    out[i].predicted = prediction(obs, i, terms);
  return out;
}

/// The observations with a simulated point's change against the baseline added to S (an
/// observation the point does not predict keeps its S).
std::vector<Observation> with_simulation(const std::vector<Observation>& obs,
                                         const std::vector<double>& baseline,
                                         const std::vector<double>& predicted) {
  std::vector<Observation> out = obs;
  for (std::size_t i = 0; i < obs.size(); ++i) {
    const double d = predicted.at(i) - baseline.at(i);
    if (std::isfinite(d)) out[i].predicted += d;
  }
  return out;
}

/// The groups' gaps with Holm's correction over them (as part 1 reports its groups).
std::vector<GroupGap> group_gaps(const std::vector<Observation>& obs,
                                 const std::vector<Group>& groups, double alpha) {
  std::vector<GroupGap> out;
  for (const Group& g : groups)
    out.push_back(group_gap(obs, g));
  // Eq. 3c where components are estimated, as part 1 does.
  bootstrap_p_values(obs, groups, GapOptions{}, out, nullptr);
  std::vector<double> p;
  for (const GroupGap& g : out)
    p.push_back(g.p);
  const std::vector<double> holm = holm_adjust(p);
  for (std::size_t g = 0; g < out.size(); ++g) {
    out[g].p_holm = holm[g];
    out[g].significant = holm[g] < alpha;
  }
  return out;
}

/// The observations with `delta` added to S (a non-finite change leaves S as it is).
std::vector<Observation> with_delta(const std::vector<Observation>& obs,
                                    const std::vector<double>& delta) {
  std::vector<Observation> out = obs;
  for (std::size_t i = 0; i < obs.size(); ++i)
    if (std::isfinite(delta[i])) out[i].predicted += delta[i];
  return out;
}

/// Eq. 9's fit: the coefficients v (v_j in [lo_j, hi_j]) minimising
///   sum_{i in indices} ((S_i + sum_j v_j col_j,i - D_i) / u_i)^2
/// by projected coordinate descent (each coordinate minimised exactly, then clamped), which
/// converges to the minimum of this convex quadratic on the box; non-finite entries count as 0.
std::vector<double> fit_columns(const std::vector<Observation>& obs,
                                const std::vector<std::size_t>& indices,
                                const std::vector<std::vector<double>>& columns,
                                const std::vector<double>& lo, const std::vector<double>& hi) {
  const std::size_t m = columns.size();
  auto entry = [&](std::size_t j, std::size_t i) {
    return std::isfinite(columns[j][i]) ? columns[j][i] : 0.0;
  };
  std::vector<double> v(m, 0.0);
  std::vector<double> residual; // (D - S - C v) / u over indices
  std::vector<double> w;
  for (std::size_t i : indices) {
    w.push_back(1.0 / weight_scale(obs[i]));
    residual.push_back((obs[i].measured - obs[i].predicted) * w.back());
  }
  for (int sweep = 0; sweep < 200; ++sweep) {
    double moved = 0.0;
    for (std::size_t j = 0; j < m; ++j) {
      double g = 0.0, h = 0.0;
      for (std::size_t q = 0; q < indices.size(); ++q) {
        const double c = entry(j, indices[q]) * w[q];
        g += c * residual[q];
        h += c * c;
      }
      if (!(h > 0.0)) continue;
      const double next = std::clamp(v[j] + g / h, lo[j], hi[j]);
      const double step = next - v[j];
      if (step == 0.0) continue;
      for (std::size_t q = 0; q < indices.size(); ++q)
        residual[q] -= step * entry(j, indices[q]) * w[q];
      v[j] = next;
      moved = std::max(moved, std::abs(step));
    }
    if (moved < 1e-12) break;
  }
  return v;
}

/// The sample sd of the folds' fits; 0 with one fold.
double sample_sd(const std::vector<double>& v) {
  return v.size() < 2 ? 0.0 : replica_sd(v);
}

} // namespace

std::vector<std::vector<double>> star_design(std::size_t k, const AxisPairs& pairs) {
  std::vector<std::vector<double>> d(1, std::vector<double>(k, 0.0));
  for (std::size_t j = 0; j < k; ++j)
    for (double s : {-1.0, 1.0}) {
      std::vector<double> t(k, 0.0);
      t[j] = s;
      d.push_back(t);
    }
  for (const auto& [j, l] : pairs) {
    DEMCAL_ASSERT(j < k && l < k && j != l, "a pair of two distinct axes of the design");
    std::vector<double> t(k, 0.0);
    t[j] = t[l] = 1.0;
    d.push_back(t);
  }
  return d;
}

AxisPairs interaction_pairs(const SearchCandidate& c) {
  AxisPairs pairs;
  for (std::size_t j = 0; j < c.parameters.size(); ++j)
    for (std::size_t l = 0; l < c.parameters.size(); ++l)
      if (!c.parameters[j].base && c.parameters[l].base) pairs.emplace_back(j, l);
  return pairs;
}

int SearchCandidate::own_parameters() const {
  return static_cast<int>(std::count_if(parameters.begin(), parameters.end(),
                                        [](const SearchParameter& p) { return !p.base; }));
}

std::map<std::string, double> decode(const SearchCandidate& c, const std::vector<double>& t) {
  DEMCAL_ASSERT(t.size() == c.parameters.size(), "a coded point of another dimension");
  std::map<std::string, double> out;
  for (std::size_t j = 0; j < t.size(); ++j) {
    const SearchParameter& p = c.parameters[j];
    out[p.base ? kBasePrefix + p.name : p.name] = p.lo + 0.5 * (t[j] + 1.0) * (p.hi - p.lo);
  }
  return out;
}

StarSurrogate::StarSurrogate(std::size_t k, const std::vector<std::vector<double>>& delta,
                             const AxisPairs& pairs)
    : k_(k), pairs_(pairs) {
  DEMCAL_ASSERT(delta.size() == 2 * k + 1 + pairs.size(),
                "a star design has 2k + 1 points and a corner per pair");
  const std::size_t n = delta.front().size();
  defined_.assign(n, 1);
  a_.assign(n, 0.0);
  b_.assign(n, std::vector<double>(k, 0.0));
  c_.assign(n, std::vector<double>(k, 0.0));
  d_.assign(n, std::vector<double>(pairs.size(), 0.0));
  for (std::size_t i = 0; i < n; ++i) {
    for (const std::vector<double>& p : delta) {
      DEMCAL_ASSERT(p.size() == n, "star points predicting different observations");
      if (!std::isfinite(p[i])) defined_[i] = 0;
    }
    if (!defined_[i]) continue;
    a_[i] = delta[0][i];
    for (std::size_t j = 0; j < k; ++j) {
      const double minus = delta[1 + 2 * j][i], plus = delta[2 + 2 * j][i];
      b_[i][j] = 0.5 * (plus - minus);
      c_[i][j] = 0.5 * (plus + minus) - a_[i];
    }
    for (std::size_t q = 0; q < pairs.size(); ++q) {
      const auto [j, l] = pairs[q];
      d_[i][q] = delta[2 * k + 1 + q][i] - delta[2 + 2 * j][i] - delta[2 + 2 * l][i] + a_[i];
    }
  }
}

double StarSurrogate::delta(std::size_t i, const std::vector<double>& t) const {
  DEMCAL_ASSERT(t.size() == k_, "a coded point of another dimension");
  double d = a_.at(i);
  for (std::size_t j = 0; j < k_; ++j)
    d += b_[i][j] * t[j] + c_[i][j] * t[j] * t[j];
  for (std::size_t q = 0; q < pairs_.size(); ++q)
    d += d_[i][q] * t[pairs_[q].first] * t[pairs_[q].second];
  return d;
}

EffectSearch search_effects(const std::vector<Observation>& obs,
                            const std::vector<std::size_t>& calibration,
                            const std::vector<std::size_t>& held_out,
                            const std::vector<Fold>& folds, const std::vector<Group>& groups,
                            const GapSummary& part1, const std::vector<SearchCandidate>& candidates,
                            const std::vector<double>& baseline, const PointSimulator& simulate,
                            const EffectSearchOptions& options) {
  if (candidates.empty()) throw InputError("the effect search needs at least one candidate");
  std::set<std::string> names;
  for (const SearchCandidate& c : candidates) {
    if (!names.insert(c.name).second)
      throw InputError("candidate effect " + c.name + " is listed twice");
    const int own = c.own_parameters();
    if (own < 1 || own > 4)
      throw InputError("candidate effect " + c.name + " must search 1 to 4 parameters of its own");
    for (std::size_t j = 0; j < c.parameters.size(); ++j)
      if (c.parameters[j].base != (j >= static_cast<std::size_t>(own)))
        throw InputError("candidate effect " + c.name +
                         ": its base parameters must follow its own parameters");
    for (const SearchParameter& p : c.parameters)
      if (!(p.lo < p.hi))
        throw InputError("candidate effect " + c.name + ": parameter " + p.name + " needs lo < hi");
  }
  if (folds.empty())
    throw InputError("the effect search needs a fold with a test part (split_for_part2)");
  if (options.grid < 3) throw InputError("the effect search's grid needs at least 3 values");
  DEMCAL_ASSERT(baseline.size() == obs.size(), "a baseline per observation");

  EffectSearch out;
  // Every distinct point is asked of the simulator once (the screening's points are points of
  // the star designs) and counted; the points asked for at once go in one call.
  std::map<EffectPoint, PointPrediction> known;
  auto simulate_all = [&](const std::vector<EffectPoint>& points) {
    std::vector<EffectPoint> ask;
    for (const EffectPoint& q : points)
      if (!known.count(q) && std::find(ask.begin(), ask.end(), q) == ask.end()) ask.push_back(q);
    if (!ask.empty()) {
      std::vector<PointPrediction> p = simulate(ask);
      DEMCAL_ASSERT(p.size() == ask.size(), "a prediction per point");
      for (std::size_t k = 0; k < ask.size(); ++k) {
        DEMCAL_ASSERT(p[k].predicted.size() == obs.size(), "a prediction per observation");
        known.emplace(ask[k], std::move(p[k]));
      }
      out.simulations += ask.size();
    }
    std::vector<PointPrediction> result;
    for (const EffectPoint& q : points)
      result.push_back(known.at(q));
    return result;
  };
  // The folds' test groups, before any effect.
  std::vector<Group> test_groups;
  for (const Fold& f : folds)
    test_groups.push_back({f.test_group, f.test});
  const std::vector<GroupGap> before = group_gaps(obs, test_groups, options.score.alpha);
  std::vector<double> u_before;
  std::vector<double> gaps_before;
  for (const GroupGap& g : before) {
    u_before.push_back(g.u_val);
    gaps_before.push_back(g.gap);
  }
  const std::vector<std::size_t> all_data = merged(calibration, held_out);

  // The screening of Eq. 9: which candidates get the full star design.
  std::vector<SearchCandidate> active = candidates;
  if (options.screen > 0 && candidates.size() > options.screen) {
    std::vector<EffectPoint> points;
    for (const SearchCandidate& c : candidates) {
      const std::vector<double> centre(c.parameters.size(), 0.0);
      points.push_back({{c.name, decode(c, centre)}});
      for (std::size_t j = 0; j < c.parameters.size(); ++j)
        if (c.parameters[j].base) {
          std::vector<double> t = centre;
          t[j] = 1.0;
          points.push_back({{c.name, decode(c, t)}});
        }
    }
    const std::vector<PointPrediction> signature = simulate_all(points);
    std::size_t next = 0;
    for (const SearchCandidate& c : candidates) {
      ScreenedEffect s;
      s.effect = c.name;
      std::vector<std::vector<double>> columns;
      std::vector<double> lo = {-2.0}, hi = {2.0};
      const PointPrediction& centre = signature[next++];
      s.runs = centre.runs;
      std::vector<double> a(obs.size());
      for (std::size_t i = 0; i < obs.size(); ++i)
        a[i] = centre.predicted[i] - baseline[i];
      columns.push_back(a);
      for (const SearchParameter& p : c.parameters)
        if (p.base) {
          const PointPrediction& shifted = signature[next++];
          s.runs.insert(s.runs.end(), shifted.runs.begin(), shifted.runs.end());
          std::vector<double> b(obs.size());
          for (std::size_t i = 0; i < obs.size(); ++i)
            b[i] = shifted.predicted[i] - centre.predicted[i];
          columns.push_back(std::move(b));
          lo.push_back(-1.0);
          hi.push_back(1.0);
        }
      auto delta_of = [&](const std::vector<double>& v) {
        std::vector<double> d(obs.size(), 0.0);
        for (std::size_t j = 0; j < columns.size(); ++j)
          for (std::size_t i = 0; i < obs.size(); ++i)
            if (std::isfinite(columns[j][i])) d[i] += v[j] * columns[j][i];
        return d;
      };
      std::vector<double> gaps_after;
      for (std::size_t f = 0; f < folds.size(); ++f) {
        const std::vector<double> v =
            fit_columns(obs, merged(calibration, folds[f].fit), columns, lo, hi);
        gaps_after.push_back(group_gap(with_delta(obs, delta_of(v)), test_groups[f]).gap);
      }
      s.score = score_effect(gaps_before, gaps_after, u_before, c.own_parameters(), options.score);
      s.alpha = fit_columns(obs, all_data, columns, lo, hi).front();
      out.screening.push_back(std::move(s));
    }
    std::stable_sort(out.screening.begin(), out.screening.end(),
                     [](const ScreenedEffect& x, const ScreenedEffect& y) {
                       return x.score.score > y.score.score;
                     });
    std::size_t simulated = 0;
    std::set<std::string> keep;
    for (ScreenedEffect& s : out.screening) {
      const auto c = std::find_if(candidates.begin(), candidates.end(),
                                  [&](const SearchCandidate& x) { return x.name == s.effect; });
      s.kept = c->remeasured || simulated++ < options.screen;
      if (s.kept) keep.insert(s.effect);
    }
    active.clear();
    for (const SearchCandidate& c : candidates)
      if (keep.count(c.name)) active.push_back(c);
  }

  // The star designs of every candidate searched, simulated together; the surrogates of Eq. 7.
  std::vector<EffectPoint> design_points;
  std::vector<std::size_t> first_point; // per candidate
  std::vector<AxisPairs> pairs;         // per candidate
  for (const SearchCandidate& c : active) {
    first_point.push_back(design_points.size());
    pairs.push_back(interaction_pairs(c));
    for (const std::vector<double>& t : star_design(c.parameters.size(), pairs.back()))
      design_points.push_back({{c.name, decode(c, t)}});
  }
  first_point.push_back(design_points.size());
  const std::vector<PointPrediction> design = simulate_all(design_points);
  std::map<std::string, StarSurrogate> surrogates;
  std::map<std::string, std::vector<std::int64_t>> runs;
  for (std::size_t e = 0; e < active.size(); ++e) {
    const SearchCandidate& c = active[e];
    std::vector<std::vector<double>> delta;
    for (std::size_t q = first_point[e]; q < first_point[e + 1]; ++q) {
      std::vector<double> d(obs.size());
      for (std::size_t i = 0; i < obs.size(); ++i)
        d[i] = design[q].predicted[i] - baseline[i];
      delta.push_back(std::move(d));
      runs[c.name].insert(runs[c.name].end(), design[q].runs.begin(), design[q].runs.end());
    }
    surrogates.emplace(c.name, StarSurrogate(c.parameters.size(), delta, pairs[e]));
  }
  auto terms_of = [&](const std::vector<std::string>& set) {
    std::vector<Term> terms;
    for (const std::string& name : set)
      terms.push_back({&surrogates.at(name), {}});
    return terms;
  };
  // Per set evaluated: each fold's fit and the test groups' gaps with it. The greedy selection's
  // first step asks again for the sets the ranking evaluated: they are fitted once.
  std::map<std::vector<std::string>, std::vector<std::vector<Term>>> fold_fits;
  std::map<std::vector<std::string>, std::vector<GroupGap>> fold_gaps;
  const GapEvaluator evaluate = [&](const std::vector<std::string>& set) {
    if (set.empty()) return before;
    if (const auto it = fold_gaps.find(set); it != fold_gaps.end()) return it->second;
    std::vector<GroupGap> after;
    std::vector<std::vector<Term>> fits;
    for (std::size_t f = 0; f < folds.size(); ++f) {
      std::vector<Term> terms = terms_of(set);
      fit_terms(obs, merged(calibration, folds[f].fit), terms, options.grid);
      after.push_back(group_gap(with_terms(obs, terms), test_groups[f]));
      fits.push_back(std::move(terms));
    }
    fold_fits[set] = std::move(fits);
    fold_gaps[set] = after;
    return after;
  };
  auto fit_all = [&](const std::vector<std::string>& set) {
    std::vector<Term> terms = terms_of(set);
    fit_terms(obs, all_data, terms, options.grid);
    return terms;
  };
  auto natural = [&](const std::vector<std::string>& set, const std::vector<Term>& terms) {
    std::map<std::string, std::map<std::string, double>> values;
    for (std::size_t e = 0; e < set.size(); ++e) {
      const auto c = std::find_if(active.begin(), active.end(),
                                  [&](const SearchCandidate& x) { return x.name == set[e]; });
      values[set[e]] = decode(*c, terms[e].t);
    }
    return values;
  };

  // The ranking: each candidate alone against the baseline, on the test groups.
  for (const SearchCandidate& c : active) {
    RankedEffect r;
    r.effect = c.name;
    r.gap_before = before;
    r.gap_after = evaluate({c.name});
    std::vector<double> gaps_after;
    for (const GroupGap& g : r.gap_after)
      gaps_after.push_back(g.gap);
    r.score = score_effect(gaps_before, gaps_after, u_before, c.own_parameters(), options.score);
    r.params = natural({c.name}, fit_all({c.name})).at(c.name);
    std::map<std::string, std::vector<double>> per_fold;
    for (const std::vector<Term>& fit : fold_fits.at({c.name}))
      for (const auto& [name, v] : decode(c, fit.front().t))
        per_fold[name].push_back(v);
    for (const auto& [name, values] : per_fold)
      r.params_sd[name] = sample_sd(values);
    r.runs = runs.at(c.name);
    out.ranking.push_back(std::move(r));
  }
  std::stable_sort(
      out.ranking.begin(), out.ranking.end(),
      [](const RankedEffect& a, const RankedEffect& b) { return a.score.score > b.score.score; });
  // The best ones confirmed by simulation at their parameters fitted on all the data.
  out.held_out_before = group_gaps(obs, groups, options.score.alpha);
  const std::size_t confirmed = std::min(options.confirm, out.ranking.size());
  std::vector<EffectPoint> confirm_points;
  for (std::size_t k = 0; k < confirmed; ++k)
    confirm_points.push_back({{out.ranking[k].effect, out.ranking[k].params}});
  const std::vector<PointPrediction> confirmations =
      confirm_points.empty() ? std::vector<PointPrediction>() : simulate_all(confirm_points);
  for (std::size_t k = 0; k < confirmed; ++k) {
    RankedEffect& r = out.ranking[k];
    const PointPrediction& p = confirmations[k];
    r.confirmed =
        group_gaps(with_simulation(obs, baseline, p.predicted), groups, options.score.alpha);
    r.runs.insert(r.runs.end(), p.runs.begin(), p.runs.end());
  }

  // Several effects: greedy forward selection on the same folds.
  std::vector<Candidate> list;
  for (const SearchCandidate& c : active)
    list.push_back({c.name, c.own_parameters()});
  out.selection = greedy_selection(list, evaluate, options.score);
  const std::vector<std::string>& selected = out.selection.selected;
  if (!selected.empty()) out.model = natural(selected, fit_all(selected));
  // The calibration data, one group per observation: what the calibration fitted.
  std::vector<Group> calibration_groups;
  for (std::size_t i : calibration)
    calibration_groups.push_back({obs[i].id, {i}});
  out.calibration_before = group_gaps(obs, calibration_groups, options.score.alpha);
  out.calibration_after = out.calibration_before;
  if (selected.empty()) {
    out.held_out_after = out.held_out_before;
  } else {
    // The simulation of the selected set at its fit on all the data: the confirmation when it is
    // one confirmed effect, else one joint point.
    const auto k = static_cast<std::size_t>(
        std::find_if(out.ranking.begin(), out.ranking.end(),
                     [&](const RankedEffect& r) { return r.effect == selected.front(); }) -
        out.ranking.begin());
    const PointPrediction p = selected.size() == 1 && k < confirmed
                                  ? confirmations[k]
                                  : simulate_all({out.model}).front();
    const std::vector<Observation> after = with_simulation(obs, baseline, p.predicted);
    out.held_out_after = group_gaps(after, groups, options.score.alpha);
    out.calibration_after = group_gaps(after, calibration_groups, options.score.alpha);
  }
  out.verdict = final_verdict(part1, out.held_out_after, !selected.empty(), options.score.alpha);
  // Effects that bring the held-out data in but push the calibration data out do not explain the
  // gap: the model would no longer pass its own calibration (a calibration datum significant
  // after them that was not before remains, under its id).
  for (std::size_t g = 0; g < calibration_groups.size(); ++g)
    if (out.verdict.verdict != "no_significant_gap" && out.calibration_after[g].significant &&
        !out.calibration_before[g].significant) {
      out.verdict.remaining.push_back(out.calibration_after[g].group);
      out.verdict.verdict = "not_explained";
    }
  return out;
}

nlohmann::json to_json(const RankedEffect& r) {
  auto gaps = [](const std::vector<GroupGap>& v) {
    nlohmann::json j = nlohmann::json::object();
    for (const GroupGap& g : v)
      j[g.group] = g.gap;
    return j;
  };
  nlohmann::json j = {{"effect", r.effect},
                      {"score", r.score.score},
                      {"score_sd", r.score.score_sd},
                      {"params", r.params},
                      {"params_sd", r.params_sd},
                      {"gap_before", gaps(r.gap_before)},
                      {"gap_after", gaps(r.gap_after)},
                      {"runs", r.runs}};
  j["confirmed"] = r.confirmed ? gaps(*r.confirmed) : nlohmann::json(nullptr);
  return j;
}

nlohmann::json to_json(const ScreenedEffect& s) {
  return {{"effect", s.effect}, {"score", s.score.score}, {"score_sd", s.score.score_sd},
          {"alpha", s.alpha},   {"kept", s.kept},         {"runs", s.runs}};
}

} // namespace demcal::diagnosis
