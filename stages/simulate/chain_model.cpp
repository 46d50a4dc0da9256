#include "stages/simulate/chain_model.hpp"

#include <cmath>
#include <numbers>

namespace endoproto::sim {

void cylinder_body(double L, double r, double ri, double rho, double& m, Vec3& com, Mat3& I) {
  m = rho * std::numbers::pi * (r * r - ri * ri) * L;
  com = Vec3(0, 0, 0.5 * L);
  const double rr = r * r + ri * ri;
  I.setZero();
  I(0, 0) = I(1, 1) = m * (3.0 * rr + L * L) / 12.0;
  I(2, 2) = m * rr / 2.0;
}

void refresh_spatial_inertia(ChainModel& model) {
  model.spatial_inertia.resize(model.mass_kg.size());
  for (size_t b = 0; b < model.mass_kg.size(); ++b)
    model.spatial_inertia[b] = spatial_inertia(model.mass_kg[b], model.com_m[b], model.inertia_com[b]);
}

ChainModel make_cylinder_chain(const std::vector<double>& lengths_m, double radius_m,
                               double inner_radius_m, double density_kg_m3, double carriage_mass_kg) {
  ChainModel model;
  model.n_links = static_cast<int>(lengths_m.size());
  const int nb = model.dofs();
  model.length_m.assign(nb, 0.0);
  model.mass_kg.assign(nb, 0.0);
  model.com_m.assign(nb, Vec3::Zero());
  model.inertia_com.assign(nb, Mat3::Zero());
  model.axis.assign(nb, JointAxis::X);
  model.link_radius_m = radius_m;
  model.mass_kg[0] = carriage_mass_kg;
  for (int i = 1; i < nb; ++i) {
    model.length_m[i] = lengths_m[i - 1];
    cylinder_body(lengths_m[i - 1], radius_m, inner_radius_m, density_kg_m3, model.mass_kg[i],
                  model.com_m[i], model.inertia_com[i]);
    model.axis[i] = (i % 2 == 1) ? JointAxis::X : JointAxis::Y;
  }
  refresh_spatial_inertia(model);
  return model;
}

}  // namespace endoproto::sim
