#include "sim/contact_model.hpp"

#include <array>

namespace cohpack {

namespace {
template <int... I>
AnyContactModel model_by_index(int index, std::integer_sequence<int, I...>) {
  static constexpr std::array<AnyContactModel, sizeof...(I)> table{
      AnyContactModel{std::in_place_index<I>}...};
  return table[index];
}
}  // namespace

AnyContactModel make_contact_model(NormalModel normal, bool sjkr, bool vdw, bool rolling) {
  const int index =
      (normal == NormalModel::Hooke ? 8 : 0) | (sjkr ? 4 : 0) | (vdw ? 2 : 0) | (rolling ? 1 : 0);
  return model_by_index(index, std::make_integer_sequence<int, 16>{});
}

}  // namespace cohpack
