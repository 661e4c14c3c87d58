// Registration table of contact laws: one type list, one row per law. Adding a law means writing
// its struct (contact_laws.hpp) and adding it to RegisteredLaws; the scenario reader, the
// validation and the kernel factory pick it up by its `name`.
#include "demcal/engine/contact_laws.hpp"

#include "demcal/util/error.hpp"
#include "force_kernel.hpp"
#include "kernel_factory.hpp"

namespace demcal::engine {

namespace {

template <class... Laws> struct LawList {};
using RegisteredLaws = LawList<HertzMindlin, Eepa>;

template <class... Laws> std::vector<std::string> names(LawList<Laws...>) {
  return {Laws::name...};
}

const Interaction* find_interaction(const std::vector<Material>& mats,
                                    const std::vector<Interaction>& inter, std::size_t a,
                                    std::size_t b) {
  // Exact pairs first, then a pair with one wildcard "*", then ("*", "*").
  auto match = [](const std::string& pattern, const std::string& name, bool wild) {
    return pattern == name || (wild && pattern == "*");
  };
  for (int wild = 0; wild < 3; ++wild)
    for (const Interaction& in : inter) {
      const int stars = (in.material_a == "*") + (in.material_b == "*");
      if (stars != wild) continue;
      const bool w = wild > 0;
      if ((match(in.material_a, mats[a].name, w) && match(in.material_b, mats[b].name, w)) ||
          (match(in.material_a, mats[b].name, w) && match(in.material_b, mats[a].name, w)))
        return &in;
    }
  return nullptr;
}

/// Params table for one law over all material pairs the run uses.
template <class Law>
std::vector<typename Law::Params> table(const std::vector<Material>& mats,
                                        const std::vector<Interaction>& inter,
                                        const std::vector<bool>& defined) {
  const std::size_t nm = mats.size();
  std::vector<typename Law::Params> out(nm * nm);
  for (std::size_t a = 0; a < nm; ++a)
    for (std::size_t b = 0; b < nm; ++b)
      if (defined[a * nm + b])
        out[a * nm + b] = Law::make(mats[a], mats[b], *find_interaction(mats, inter, a, b));
  return out;
}

template <class PP, class... Ws>
std::unique_ptr<ForceKernel> with_wall_law(const std::string& wall_law, LawList<Ws...>,
                                           const KernelInputs& in) {
  std::unique_ptr<ForceKernel> out;
  auto build = [&]<class WL>() {
    auto k = std::make_unique<ForceKernelT<PP, WL>>(
        table<PP>(in.materials, in.interactions, in.pp_used),
        table<WL>(in.materials, in.interactions, in.wall_used), in.materials.size());
    k->set_defined(in.pp_used, in.wall_used);
    out = std::move(k);
  };
  ((wall_law == Ws::name ? (build.template operator()<Ws>(), 0) : 0), ...);
  return out;
}

template <class... Ps>
std::unique_ptr<ForceKernel> with_pair_law(const std::string& pair_law, const std::string& wall_law,
                                           LawList<Ps...>, const KernelInputs& in) {
  std::unique_ptr<ForceKernel> out;
  ((pair_law == Ps::name ? (out = with_wall_law<Ps>(wall_law, RegisteredLaws{}, in), 0) : 0), ...);
  return out;
}

} // namespace

std::vector<std::string> contact_law_names() {
  return names(RegisteredLaws{});
}

bool is_contact_law(const std::string& name) {
  for (const std::string& n : contact_law_names())
    if (n == name) return true;
  return false;
}

std::unique_ptr<ForceKernel> make_force_kernel(const KernelInputs& in) {
  const std::size_t nm = in.materials.size();
  // One law for all particle-particle pairs and one for all particle-wall pairs: the law is fixed
  // for the run, so the contact loop never branches on it.
  std::string pair_law, wall_law;
  auto pick = [&](std::string& chosen, const std::vector<bool>& used, const char* what) {
    for (std::size_t a = 0; a < nm; ++a)
      for (std::size_t b = 0; b < nm; ++b) {
        if (!used[a * nm + b]) continue;
        const Interaction* it = find_interaction(in.materials, in.interactions, a, b);
        if (!it)
          throw InputError(std::string("no interaction defined for the ") + what + " pair (" +
                           in.materials[a].name + ", " + in.materials[b].name + ")");
        if (!chosen.empty() && chosen != it->model)
          throw InputError(std::string("all ") + what +
                           " interactions must use one contact model; found \"" + chosen +
                           "\" and \"" + it->model + "\"");
        chosen = it->model;
      }
  };
  pick(pair_law, in.pp_used, "particle-particle");
  pick(wall_law, in.wall_used, "particle-wall");
  if (pair_law.empty()) pair_law = HertzMindlin::name;
  if (wall_law.empty()) wall_law = HertzMindlin::name;
  auto k = with_pair_law(pair_law, wall_law, RegisteredLaws{}, in);
  if (!k)
    throw InputError("unknown contact model \"" + (is_contact_law(pair_law) ? wall_law : pair_law) +
                     "\"");
  return k;
}

} // namespace demcal::engine
