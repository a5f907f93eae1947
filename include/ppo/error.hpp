/// \file
/// The error type of the ppo library.
#pragma once

#include <stdexcept>
#include <string>

namespace ppo {
/// Every rejected input of ppo (a tensor of the wrong shape, a corrupt checkpoint) throws it;
/// the message names the tensor, file or field at fault.
struct Error : std::runtime_error {
  /// Builds an error carrying \p what as its message.
  explicit Error(const std::string& what) : std::runtime_error(what) {}
};
}  // namespace ppo
