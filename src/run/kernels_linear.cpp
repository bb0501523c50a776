// The kernels of the LinearNormal law (run/kernel_product.hpp); one file per law spreads the build.
#include "run/kernel_product.hpp"

namespace chute {
template std::unique_ptr<KernelBase> make_kernel_for<LinearNormal>(const LinearNormal&, const Scene&, BedDiscs, const ForceSetup&);
}  // namespace chute
