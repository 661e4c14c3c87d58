#pragma once
// Contact arithmetic written once over a real type R: double (one contact) or Lanes, a
// std::experimental::native_simd<double> holding as many contacts as the build's vector unit
// (2 with SSE2, 4 with AVX2, 8 with AVX-512). A contact law whose eval is a template over R
// (HertzMindlin) runs the touching particle pairs of a step several at a time
// (force_kernel.hpp); with R = double the same code is the law of every other contact.
//
// Same bits in both: the lanes evaluate each contact with the same IEEE operations in the same
// order as the scalar code (sqrt and division are correctly rounded in both, the engine is
// compiled with -ffp-contract=off so no multiply-add is fused in either), and branches are
// written as selects of both sides (select below), which pick the value the branch would have
// computed. A run's forces therefore do not depend on the vector width.
// Everything here is always inlined: a call would pass the lanes through memory.
#include <cmath>
#include <cstdint>
#include <experimental/simd>
#include <type_traits>

#include "demcal/engine/vec3.hpp"

namespace demcal::engine {

namespace stdx = std::experimental;
using Lanes = stdx::native_simd<double>;
inline constexpr std::size_t kLanes = Lanes::size();

/// A 3-vector of lanes: component c of lane l is contact l's.
template <class R> struct Vec3L { R x = R(0.0), y = R(0.0), z = R(0.0); };

/// The 3-vector of real type R: Vec3 itself for double.
template <class R> using V3 = std::conditional_t<std::is_same_v<R, double>, Vec3, Vec3L<R>>;
/// What a comparison of two R yields: bool for double, a lane mask for Lanes.
template <class R>
using Mask = std::conditional_t<std::is_same_v<R, double>, bool, typename Lanes::mask_type>;

template <class R>
[[gnu::always_inline]] inline Vec3L<R> operator+(const Vec3L<R>& a, const Vec3L<R>& b) {
  return {a.x + b.x, a.y + b.y, a.z + b.z};
}
template <class R>
[[gnu::always_inline]] inline Vec3L<R> operator-(const Vec3L<R>& a, const Vec3L<R>& b) {
  return {a.x - b.x, a.y - b.y, a.z - b.z};
}
template <class R> [[gnu::always_inline]] inline Vec3L<R> operator-(const Vec3L<R>& a) {
  return {-a.x, -a.y, -a.z};
}
template <class R> [[gnu::always_inline]] inline Vec3L<R> operator*(const Vec3L<R>& a, const R& s) {
  return {a.x * s, a.y * s, a.z * s};
}
template <class R> [[gnu::always_inline]] inline Vec3L<R> operator*(const Vec3L<R>& a, double s) {
  return {a.x * s, a.y * s, a.z * s};
}
template <class R> [[gnu::always_inline]] inline R dot(const Vec3L<R>& a, const Vec3L<R>& b) {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}
template <class R>
[[gnu::always_inline]] inline Vec3L<R> cross(const Vec3L<R>& a, const Vec3L<R>& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
template <class R> [[gnu::always_inline]] inline R norm2(const Vec3L<R>& a) {
  return dot(a, a);
}

/// Square root of either real type.
[[gnu::always_inline]] inline double sqrt_of(double x) {
  return std::sqrt(x);
}
[[gnu::always_inline]] inline Lanes sqrt_of(const Lanes& x) {
  return stdx::sqrt(x);
}

/// m ? a : b, lane by lane.
[[gnu::always_inline]] inline double select(bool m, double a, double b) {
  return m ? a : b;
}
[[gnu::always_inline]] inline Vec3 select(bool m, const Vec3& a, const Vec3& b) {
  return m ? a : b;
}
[[gnu::always_inline]] inline Lanes select(const Lanes::mask_type& m, const Lanes& a,
                                           const Lanes& b) {
  Lanes r = b;
  stdx::where(m, r) = a;
  return r;
}
[[gnu::always_inline]] inline Vec3L<Lanes> select(const Lanes::mask_type& m, const Vec3L<Lanes>& a,
                                                  const Vec3L<Lanes>& b) {
  return {select(m, a.x, b.x), select(m, a.y, b.y), select(m, a.z, b.z)};
}

/// Lane l holds a[idx[l]] (a gather of kLanes entries).
[[gnu::always_inline]] inline Lanes gather_lanes(const double* a, const std::uint32_t* idx) {
  return Lanes([&](auto l) { return a[idx[l]]; });
}
[[gnu::always_inline]] inline Vec3L<Lanes> gather_lanes(const Vec3* a, const std::uint32_t* idx) {
  return {Lanes([&](auto l) { return a[idx[l]].x; }), Lanes([&](auto l) { return a[idx[l]].y; }),
          Lanes([&](auto l) { return a[idx[l]].z; })};
}
/// The member m of the entries a[idx[l]].
template <class T>
[[gnu::always_inline]] inline Vec3L<Lanes> gather_lanes(const T* a, const std::uint32_t* idx,
                                                        Vec3 T::*m) {
  return {Lanes([&](auto l) { return (a[idx[l]].*m).x; }),
          Lanes([&](auto l) { return (a[idx[l]].*m).y; }),
          Lanes([&](auto l) { return (a[idx[l]].*m).z; })};
}
/// Lane l of v as a Vec3.
[[gnu::always_inline]] inline Vec3 lane(const Vec3L<Lanes>& v, std::size_t l) {
  return {v.x[l], v.y[l], v.z[l]};
}

} // namespace demcal::engine
