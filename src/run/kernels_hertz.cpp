// The kernels of the HertzNormal law (run/kernel_product.hpp); one file per law spreads the build.
#include "run/kernel_product.hpp"

namespace chute {
template std::unique_ptr<KernelBase> make_kernel_for<HertzNormal>(const HertzNormal&, const Scene&, BedDiscs, const ForceSetup&);
}  // namespace chute
