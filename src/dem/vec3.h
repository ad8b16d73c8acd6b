// Small 3-vector used by the contact kernels and the geometry code.
#pragma once

#include <cmath>

namespace cofsweep::dem {

struct Vec3 {
  double x = 0.0;
  double y = 0.0;
  double z = 0.0;

  constexpr Vec3() = default;
  constexpr Vec3(double x_, double y_, double z_) : x(x_), y(y_), z(z_) {}

  constexpr Vec3& operator+=(const Vec3& o) {
    x += o.x;
    y += o.y;
    z += o.z;
    return *this;
  }
  constexpr Vec3& operator-=(const Vec3& o) {
    x -= o.x;
    y -= o.y;
    z -= o.z;
    return *this;
  }
  constexpr Vec3& operator*=(double s) {
    x *= s;
    y *= s;
    z *= s;
    return *this;
  }
};

constexpr Vec3 operator+(Vec3 a, const Vec3& b) { return a += b; }
constexpr Vec3 operator-(Vec3 a, const Vec3& b) { return a -= b; }
constexpr Vec3 operator-(const Vec3& a) { return {-a.x, -a.y, -a.z}; }
constexpr Vec3 operator*(Vec3 a, double s) { return a *= s; }
constexpr Vec3 operator*(double s, Vec3 a) { return a *= s; }
constexpr Vec3 operator/(const Vec3& a, double s) { return {a.x / s, a.y / s, a.z / s}; }

constexpr double dot(const Vec3& a, const Vec3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
constexpr Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
constexpr double norm2(const Vec3& a) { return dot(a, a); }
inline double norm(const Vec3& a) { return std::sqrt(norm2(a)); }
inline Vec3 normalized(const Vec3& a) { return a / norm(a); }

// A symmetric 3x3 tensor built from sums of w n n^T (e.g. the stiffness of the contacts
// on a wall, each along its normal n).
struct SymmetricTensor {
  double xx = 0.0, yy = 0.0, zz = 0.0, xy = 0.0, xz = 0.0, yz = 0.0;

  constexpr void add_outer(const Vec3& n, double w) {
    xx += w * n.x * n.x;
    yy += w * n.y * n.y;
    zz += w * n.z * n.z;
    xy += w * n.x * n.y;
    xz += w * n.x * n.z;
    yz += w * n.y * n.z;
  }
  // a^T T a: the component along a unit vector a.
  [[nodiscard]] constexpr double along(const Vec3& a) const {
    return xx * a.x * a.x + yy * a.y * a.y + zz * a.z * a.z + 2.0 * (xy * a.x * a.y + xz * a.x * a.z + yz * a.y * a.z);
  }
};

}  // namespace cofsweep::dem
