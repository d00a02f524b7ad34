#pragma once

#include <Eigen/Core>

namespace pedonav::core {

// skew(v)·u = v × u.
Eigen::Matrix3d skew(const Eigen::Vector3d& v);

// Rotation matrix of the rotation vector phi_rad (axis·angle), by the formula the paper uses:
// I + sin σ/σ·B + (1 − cos σ)/σ²·B², B = skew(phi), σ = |phi|. Below σ = 1e-2 the coefficients
// come from their Taylor series, exact to double precision and free of 0/0.
Eigen::Matrix3d exp_so3(const Eigen::Vector3d& phi_rad);

// Moves a matrix that has drifted slightly from orthonormal back to the nearest rotation (its polar
// factor) to second order in the drift. Cheap enough to run after every update; a matrix far from
// a rotation needs an SVD instead.
Eigen::Matrix3d orthonormalize(const Eigen::Matrix3d& m);

// Largest absolute entry of mᵀm − I.
double orthonormality_error(const Eigen::Matrix3d& m);

}  // namespace pedonav::core
