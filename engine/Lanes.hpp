#pragma once
#include <cmath>
#if defined(__SSE2__)
#include <emmintrin.h>  // SSE2: part of every x86-64 CPU, so no -m flag is needed
#endif

namespace grainfork::lanes {

#if defined(__SSE2__)
/// Two doubles evaluated side by side (SSE2). Every operation is the IEEE-754 operation of each
/// lane, so a formula written once for `double` and for `D2` gives the same bits per lane; the
/// point is throughput: one packed division or square root costs about what a scalar one does,
/// and the contact law spends most of its time in three of each.
struct D2 {
    __m128d v;
    D2() = default;
    explicit D2(__m128d x) : v(x) {}
    D2(double x) : v(_mm_set1_pd(x)) {}  // NOLINT: broadcasts, like a scalar in a formula
    static D2 of(double lane0, double lane1) { return D2(_mm_set_pd(lane1, lane0)); }
    double lane0() const { return _mm_cvtsd_f64(v); }
    double lane1() const { return _mm_cvtsd_f64(_mm_unpackhi_pd(v, v)); }
};
/// Per-lane truth value (all bits set or clear), the result of comparing two D2.
struct M2 {
    __m128d m;
};

inline D2 operator+(D2 a, D2 b) {
    return D2(_mm_add_pd(a.v, b.v));
}
inline D2 operator-(D2 a, D2 b) {
    return D2(_mm_sub_pd(a.v, b.v));
}
inline D2 operator*(D2 a, D2 b) {
    return D2(_mm_mul_pd(a.v, b.v));
}
inline D2 operator/(D2 a, D2 b) {
    return D2(_mm_div_pd(a.v, b.v));
}
// sign flip, as -x
inline D2 operator-(D2 a) {
    return D2(_mm_xor_pd(a.v, _mm_set1_pd(-0.0)));
}
inline D2 sqrt(D2 a) {
    return D2(_mm_sqrt_pd(a.v));
}
// clears the sign bit, as std::abs
inline D2 abs(D2 a) {
    return D2(_mm_andnot_pd(_mm_set1_pd(-0.0), a.v));
}
// false on NaN, as >
inline M2 operator>(D2 a, D2 b) {
    return M2{_mm_cmpgt_pd(a.v, b.v)};
}
// true on NaN, as !=
inline M2 operator!=(D2 a, D2 b) {
    return M2{_mm_cmpneq_pd(a.v, b.v)};
}
inline M2 operator&(M2 a, M2 b) {
    return {_mm_and_pd(a.m, b.m)};
}
inline bool any(M2 a) {
    return _mm_movemask_pd(a.m) != 0;
}
inline bool lane0(M2 a) {
    return (_mm_movemask_pd(a.m) & 1) != 0;
}
inline bool lane1(M2 a) {
    return (_mm_movemask_pd(a.m) & 2) != 0;
}
/// a where m, else b.
inline D2 select(M2 m, D2 a, D2 b) {
    return D2(_mm_or_pd(_mm_and_pd(m.m, a.v), _mm_andnot_pd(m.m, b.v)));
}

#else  // no SSE2 (not x86-64): the same interface on two plain doubles, the same bits
/// Two doubles evaluated side by side; see the SSE2 version above.
struct D2 {
    double a, b;
    D2() = default;
    D2(double x) : a(x), b(x) {}  // NOLINT: broadcasts, like a scalar in a formula
    D2(double x, double y) : a(x), b(y) {}
    static D2 of(double lane0, double lane1) { return D2(lane0, lane1); }
    double lane0() const { return a; }
    double lane1() const { return b; }
};
struct M2 {
    bool a, b;
};
inline D2 operator+(D2 x, D2 y) {
    return D2(x.a + y.a, x.b + y.b);
}
inline D2 operator-(D2 x, D2 y) {
    return D2(x.a - y.a, x.b - y.b);
}
inline D2 operator*(D2 x, D2 y) {
    return D2(x.a * y.a, x.b * y.b);
}
inline D2 operator/(D2 x, D2 y) {
    return D2(x.a / y.a, x.b / y.b);
}
inline D2 operator-(D2 x) {
    return D2(-x.a, -x.b);
}
inline D2 sqrt(D2 x) {
    return D2(std::sqrt(x.a), std::sqrt(x.b));
}
inline D2 abs(D2 x) {
    return D2(std::abs(x.a), std::abs(x.b));
}
inline M2 operator>(D2 x, D2 y) {
    return M2{x.a > y.a, x.b > y.b};
}
inline M2 operator!=(D2 x, D2 y) {
    return M2{x.a != y.a, x.b != y.b};
}
inline M2 operator&(M2 x, M2 y) {
    return M2{x.a && y.a, x.b && y.b};
}
inline bool any(M2 x) {
    return x.a || x.b;
}
inline bool lane0(M2 x) {
    return x.a;
}
inline bool lane1(M2 x) {
    return x.b;
}
inline D2 select(M2 m, D2 x, D2 y) {
    return D2(m.a ? x.a : y.a, m.b ? x.b : y.b);
}
#endif

// The same vocabulary for plain doubles, so one formula serves both.
using std::abs;
using std::sqrt;
inline bool any(bool a) {
    return a;
}
inline double select(bool m, double a, double b) {
    return m ? a : b;
}

template <class V>
struct MaskOf;
template <>
struct MaskOf<double> {
    using type = bool;
};
template <>
struct MaskOf<D2> {
    using type = M2;
};
template <class V>
using Mask = typename MaskOf<V>::type;

}  // namespace grainfork::lanes
