#pragma once
// The kernels behind the engine: one per (contact law x integrator), each the hot loop
// instantiated for its law, behind one small interface the engine calls once per chunk of steps
// (so the loop itself never branches on effects). The product is generated here; each normal
// family's kernels are compiled in a file of their own (run/kernels_*.cpp) so that the build
// spreads over the cores.

#include <memory>
#include <string>
#include <vector>

#include "core/contact_law.hpp"
#include "core/discs.hpp"
#include "core/scene.hpp"
#include "kernel/chute_forces.hpp"
#include "run/engine.hpp"

namespace chute {

class KernelBase {
 public:
  virtual ~KernelBase() = default;
  virtual std::string name() const = 0;
  virtual void start(Discs& d, DissipationLedger& ledger, double dt) = 0;
  // Steps done: fewer than asked when a guard trips.
  virtual long advance(Discs& d, DissipationLedger& ledger, double dt, long steps, long first_step,
                       const GuardLimits& limits, GuardTrip& trip) = 0;
  virtual std::vector<NamedArray> integrator_state() const = 0;
  virtual void set_integrator_state(std::vector<NamedArray> state) = 0;
  virtual const std::vector<double>& neighbour_origin_x() const = 0;
  virtual const std::vector<double>& neighbour_origin_y() const = 0;
  virtual void restore_neighbours(const Discs& d, const std::vector<double>& x0, const std::vector<double>& y0) = 0;
  virtual std::vector<double> contact_history(std::size_t n) const = 0;
  virtual void set_contact_history(const std::vector<double>& triples, std::size_t n) = 0;
  virtual bool has_history() const = 0;
  virtual void set_threads(int threads, std::size_t threaded_from) = 0;
  virtual double max_overlap_ratio() const = 0;
  virtual long neighbour_builds() const = 0;
  virtual std::size_t occupied_cells() const = 0;
  virtual double elastic_energy(const Discs& d) = 0;  // springs included
  virtual void contacts(const Discs& d, ContactList& out) = 0;  // ChuteForces::collect_contacts
};

// Every kernel of one normal law (with each tangential part and integrator the scene can ask
// for); defined in run/kernel_product.hpp, instantiated once per family.
template <class Normal>
std::unique_ptr<KernelBase> make_kernel_for(const Normal& normal, const Scene& s, BedDiscs bed, const ForceSetup& setup);

}  // namespace chute
