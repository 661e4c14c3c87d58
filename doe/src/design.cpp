// Design modifiers (centre points, replicates, run order) and the named-design entry point.
#include <cerrno>
#include <cstdlib>
#include <random>

#include "demcal/doe/design.hpp"
#include "demcal/doe/random.hpp"
#include "demcal/util/error.hpp"

namespace demcal::doe {

namespace {

Eigen::MatrixXd permute_rows(const Eigen::MatrixXd& m, const std::vector<std::size_t>& order) {
  Eigen::MatrixXd out(m.rows(), m.cols());
  for (std::size_t i = 0; i < order.size(); ++i)
    out.row(static_cast<Eigen::Index>(i)) = m.row(static_cast<Eigen::Index>(order[i]));
  return out;
}

void check_run_order(const Design& d) {
  DEMCAL_ASSERT(d.run_order.size() == d.runs(), "run_order must list every run");
  DEMCAL_ASSERT(d.dummy.cols() == 0 || d.dummy.rows() == d.coded.rows(),
                "dummy columns must have one row per run");
}

// A design built by hand may leave `dummy` empty (0 x 0); give it one (empty) row per run.
Design normalized(Design d) {
  check_run_order(d);
  if (d.dummy.cols() == 0) d.dummy.resize(d.coded.rows(), 0);
  return d;
}

} // namespace

Eigen::MatrixXd Design::coded_in_run_order() const {
  check_run_order(*this);
  return permute_rows(coded, run_order);
}

Eigen::MatrixXd Design::dummy_in_run_order() const {
  check_run_order(*this);
  if (dummy.cols() == 0) return Eigen::MatrixXd(coded.rows(), 0);
  return permute_rows(dummy, run_order);
}

Design add_center_points(Design d, std::size_t n) {
  d = normalized(std::move(d));
  if (n == 0) return d;
  if (n > 1000) throw InputError("at most 1000 centre points (got " + std::to_string(n) + ")");
  const Eigen::Index r = d.coded.rows(), add = static_cast<Eigen::Index>(n);
  d.coded.conservativeResize(r + add, Eigen::NoChange);
  d.coded.bottomRows(add).setZero();
  d.dummy.conservativeResize(r + add, Eigen::NoChange);
  d.dummy.bottomRows(add).setZero();
  for (std::size_t i = 0; i < n; ++i)
    d.run_order.push_back(static_cast<std::size_t>(r) + i);
  d.center_points += n;
  return d;
}

Design replicate(Design d, std::size_t times) {
  d = normalized(std::move(d));
  if (times < 1 || times > 100)
    throw InputError("replicates must be 1 to 100 (got " + std::to_string(times) + ")");
  if (times == 1) return d;
  const Eigen::Index r = d.coded.rows();
  const auto t = static_cast<Eigen::Index>(times);
  Eigen::MatrixXd coded = d.coded.replicate(t, 1);
  Eigen::MatrixXd dummy = d.dummy.replicate(t, 1);
  std::vector<std::size_t> order;
  for (std::size_t c = 0; c < times; ++c)
    for (std::size_t i : d.run_order)
      order.push_back(i + c * static_cast<std::size_t>(r));
  d.coded = std::move(coded);
  d.dummy = std::move(dummy);
  d.run_order = std::move(order);
  d.center_points *= times;
  d.replicates *= times;
  return d;
}

Design randomize_run_order(Design d, std::uint64_t seed) {
  check_run_order(d);
  std::mt19937_64 rng(seed);
  for (std::size_t i = 0; i < d.runs(); ++i)
    d.run_order[i] = i;
  portable_shuffle(d.run_order, rng);
  return d;
}

DesignRequest parse_design_request(const std::string& text) {
  DesignRequest r;
  if (text == "pb12" || text == "pb20" || text == "pb24") {
    r.type = DesignRequest::Type::plackett_burman;
    r.pb_runs = static_cast<std::size_t>(std::stoul(text.substr(2)));
  } else if (text == "bbd") {
    r.type = DesignRequest::Type::box_behnken;
  } else if (text == "ccd") {
    r.type = DesignRequest::Type::central_composite;
  } else if (text == "ff") {
    r.type = DesignRequest::Type::full_factorial;
  } else if (text.rfind("lhs:", 0) == 0) {
    r.type = DesignRequest::Type::latin_hypercube;
    const std::string n = text.substr(4);
    char* end = nullptr;
    errno = 0;
    const unsigned long long v = std::strtoull(n.c_str(), &end, 10);
    if (n.empty() || n[0] == '-' || n[0] == '+' || *end != '\0' || errno != 0 || v < 2 || v > 10000)
      throw InputError("design \"" + text + "\": lhs:N needs a run count N in [2, 10000]");
    r.lhs_runs = static_cast<std::size_t>(v);
  } else {
    throw InputError("unknown design \"" + text +
                     "\" (allowed: pb12, pb20, pb24, bbd, ccd, ff, lhs:N)");
  }
  return r;
}

Design generate(const DesignRequest& request, std::size_t k) {
  const std::size_t center = request.center_points.value_or(0);
  Design d;
  switch (request.type) {
  case DesignRequest::Type::plackett_burman:
    d = add_center_points(plackett_burman(request.pb_runs, k), center);
    break;
  case DesignRequest::Type::box_behnken:
    d = box_behnken(k,
                    request.center_points ? *request.center_points : box_behnken_center_points(k));
    break;
  case DesignRequest::Type::central_composite:
    d = central_composite(k, request.ccd, center);
    break;
  case DesignRequest::Type::full_factorial:
    d = full_factorial(k, center);
    break;
  case DesignRequest::Type::latin_hypercube:
    d = add_center_points(latin_hypercube(request.lhs_runs, k, request.lhs), center);
    break;
  }
  d = replicate(std::move(d), request.replicates);
  if (request.randomize_seed) d = randomize_run_order(std::move(d), *request.randomize_seed);
  return d;
}

} // namespace demcal::doe
