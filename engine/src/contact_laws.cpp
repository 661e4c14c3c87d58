// Registration table of contact laws: one type list, one row per law. Adding a law means writing
// its struct (contact_laws.hpp) and adding it to RegisteredLaws; the scenario reader, the
// validation and the kernel factory pick it up by its `name`. The kernel is instantiated over the
// whole list, and every material pair uses the law its interaction names.
#include "demcal/engine/contact_laws.hpp"

#include <algorithm>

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

/// Params table of one law over the material pairs that use it (law[pair] == index).
template <class Law>
std::vector<typename Law::Params> table(const std::vector<Material>& mats,
                                        const std::vector<Interaction>& inter,
                                        const std::vector<int>& law, int index) {
  const std::size_t nm = mats.size();
  std::vector<typename Law::Params> out(nm * nm);
  for (std::size_t a = 0; a < nm; ++a)
    for (std::size_t b = 0; b < nm; ++b)
      if (law[a * nm + b] == index)
        out[a * nm + b] = Law::make(mats[a], mats[b], *find_interaction(mats, inter, a, b));
  return out;
}

template <class... Laws>
std::unique_ptr<ForceKernel> build(LawList<Laws...>, const KernelInputs& in,
                                   std::vector<int> pair_law, std::vector<int> wall_law) {
  auto k = std::make_unique<ForceKernelT<Laws...>>(in.materials.size(), pair_law, wall_law,
                                                   in.energy_budget);
  int index = 0;
  ((k->template set_params<Laws>(table<Laws>(in.materials, in.interactions, pair_law, index),
                                 table<Laws>(in.materials, in.interactions, wall_law, index)),
    ++index),
   ...);
  return k;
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
  const std::vector<std::string> laws = contact_law_names();
  // Each material pair in use names its law, once per run; the kernel runs every law's own
  // instantiation of the contact loop over the contacts of that law.
  auto resolve = [&](const std::vector<bool>& used, const char* what) {
    std::vector<int> law(nm * nm, -1);
    for (std::size_t a = 0; a < nm; ++a)
      for (std::size_t b = 0; b < nm; ++b) {
        if (!used[a * nm + b]) continue;
        const Interaction* it = find_interaction(in.materials, in.interactions, a, b);
        if (!it)
          throw InputError(std::string("no interaction defined for the ") + what + " pair (" +
                           in.materials[a].name + ", " + in.materials[b].name + ")");
        const auto named = std::find(laws.begin(), laws.end(), it->model);
        if (named == laws.end()) throw InputError("unknown contact model \"" + it->model + "\"");
        law[a * nm + b] = static_cast<int>(named - laws.begin());
      }
    return law;
  };
  return build(RegisteredLaws{}, in, resolve(in.pp_used, "particle-particle"),
               resolve(in.wall_used, "particle-wall"));
}

} // namespace demcal::engine
