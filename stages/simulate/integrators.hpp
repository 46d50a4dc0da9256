// Explicit Runge-Kutta steps for y' = f(t, y), as the paper uses (RK2, RK4). The workspace is
// sized once; a step allocates nothing. `deriv(t, y, dydt)` must write dydt (same size as y).
#pragma once

#include <Eigen/Core>

namespace endoproto::sim {

struct RungeKuttaWorkspace {
  Eigen::VectorXd k1, k2, k3, k4, tmp;
  explicit RungeKuttaWorkspace(Eigen::Index n = 0) { resize(n); }
  void resize(Eigen::Index n) {
    k1.setZero(n); k2.setZero(n); k3.setZero(n); k4.setZero(n); tmp.setZero(n);
  }
};

// Heun's method (explicit trapezoid), second order.
template <class Deriv>
void rk2_step(Deriv&& deriv, double t, double dt, Eigen::VectorXd& y, RungeKuttaWorkspace& w) {
  deriv(t, y, w.k1);
  w.tmp = y + dt * w.k1;
  deriv(t + dt, w.tmp, w.k2);
  y += (0.5 * dt) * (w.k1 + w.k2);
}

// The classical fourth-order method.
template <class Deriv>
void rk4_step(Deriv&& deriv, double t, double dt, Eigen::VectorXd& y, RungeKuttaWorkspace& w) {
  deriv(t, y, w.k1);
  w.tmp = y + (0.5 * dt) * w.k1;
  deriv(t + 0.5 * dt, w.tmp, w.k2);
  w.tmp = y + (0.5 * dt) * w.k2;
  deriv(t + 0.5 * dt, w.tmp, w.k3);
  w.tmp = y + dt * w.k3;
  deriv(t + dt, w.tmp, w.k4);
  y += (dt / 6.0) * (w.k1 + 2.0 * w.k2 + 2.0 * w.k3 + w.k4);
}

}  // namespace endoproto::sim
