#pragma once
// Factors of a designed experiment and their coding.
//
// Every design in demcal is generated in coded units, x in [-1, +1] for the box of the study (star
// points of a rotatable central composite design lie outside it). A Factor maps its natural range
// [low, high] onto that box:
//   linear: x = (2 v - (high + low)) / (high - low)
//   log:    x = (2 log10 v - (log10 high + log10 low)) / (log10 high - log10 low)
// The log scale is the one for quantities spanning decades (surface energy, stiffness): equal coded
// steps are equal ratios, and the centre point is the geometric mean of the bounds.
//
// Derived quantities express a physical parameter that the simulation needs but that is not itself
// a design factor. The seed paper (Pantaleev et al. 2017, section 5) designs in the relative
// frictions chi = mu_pg / mu_pp and psi = mu_pb / mu_pp, bounded by 1, so that wall friction never
// exceeds particle-particle friction however the factors are combined; the simulation consumes
// mu_pg = chi * mu_pp. That is a DerivedQuantity of kind product with ratio_max = 1.
#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace demcal {
class JsonNode;
} // namespace demcal

namespace demcal::doe {

enum class Scale { linear, log };

/// "linear" or "log".
const char* to_string(Scale s);

struct Factor {
  std::string name;
  double low = -1.0;
  double high = 1.0;
  Scale scale = Scale::linear;

  /// Natural value -> coded value (-1 at low, +1 at high). Values outside [low, high] map outside
  /// [-1, 1]. A log-scale factor needs v > 0 (InputError otherwise).
  double encode(double natural) const;
  /// Coded value -> natural value; exact at the bounds (decode(-1) == low, decode(1) == high).
  double decode(double coded) const;
};

/// Kinds of derived quantity. The file format names them ("product"); new kinds are added here and
/// in DerivedQuantity::evaluate.
enum class DerivedKind { product };

/// A physical quantity computed from two factors, e.g. mu_pg = chi * mu_pp.
struct DerivedQuantity {
  std::string name;
  DerivedKind kind = DerivedKind::product;
  std::array<std::string, 2> operands;
  /// For a product ratio * base: operands[0] is a dimensionless ratio that must stay within
  /// [0, ratio_max], which guarantees name <= ratio_max * operands[1] (for a non-negative base).
  /// FactorSpace checks the ratio factor's bounds when it is built, and check_points checks every
  /// design point (star points of a rotatable CCD leave the [low, high] box).
  std::optional<double> ratio_max;

  double evaluate(double a, double b) const;
};

/// The ordered set of factors of a study, plus the derived quantities built from them.
class FactorSpace {
public:
  FactorSpace() = default;
  /// Validates names (non-empty, unique, usable in term names and CSV headers), bounds (finite,
  /// low < high; log scale needs low > 0) and the derived quantities (operands are factors, names
  /// unique, ratio bounds respected). Throws InputError.
  explicit FactorSpace(std::vector<Factor> factors, std::vector<DerivedQuantity> derived = {});

  /// Reads a factor file: {"factors": [{"name", "low", "high", "scale"}...], "derived": [...]}.
  /// "scale" defaults to "linear"; "derived" is optional. InputError names file, JSON path, range.
  static FactorSpace load(const std::string& file);
  /// The same from a parsed document; `file` is only used in messages.
  static FactorSpace from_json(const nlohmann::json& j, const std::string& file);
  /// The same from a node inside a larger document (messages carry the node's JSON path).
  static FactorSpace from_json(const JsonNode& node);
  /// Round-trips through from_json.
  nlohmann::json to_json() const;

  std::size_t size() const { return factors_.size(); }
  bool empty() const { return factors_.empty(); }
  const Factor& operator[](std::size_t i) const { return factors_[i]; }
  const std::vector<Factor>& factors() const { return factors_; }
  const std::vector<DerivedQuantity>& derived() const { return derived_; }
  std::vector<std::string> names() const;
  std::optional<std::size_t> find(const std::string& name) const;
  /// Index of a factor; InputError listing the known names when absent.
  std::size_t index(const std::string& name) const;

  /// One point (length size()).
  Eigen::VectorXd encode(const Eigen::VectorXd& natural) const;
  Eigen::VectorXd decode(const Eigen::VectorXd& coded) const;
  /// Row-wise: runs x size().
  Eigen::MatrixXd encode_rows(const Eigen::MatrixXd& natural) const;
  Eigen::MatrixXd decode_rows(const Eigen::MatrixXd& coded) const;

  /// Names of the quantities a simulation receives: the factors, then the derived quantities.
  std::vector<std::string> physical_names() const;
  /// Values matching physical_names() for one natural-unit point.
  std::vector<double> physical(const Eigen::VectorXd& natural) const;
  /// Rejects natural-unit points (rows) that break a ratio bound or give a non-positive value of a
  /// log-scale factor; `what` names the design in the message (e.g. "ccd rotatable").
  void check_points(const Eigen::MatrixXd& natural, const std::string& what) const;

  friend bool operator==(const FactorSpace& a, const FactorSpace& b);

private:
  std::vector<Factor> factors_;
  std::vector<DerivedQuantity> derived_;
};

bool operator==(const Factor& a, const Factor& b);
bool operator==(const DerivedQuantity& a, const DerivedQuantity& b);

} // namespace demcal::doe
