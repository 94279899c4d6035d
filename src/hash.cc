#include "hash.h"

#include <spdlog/fmt/fmt.h>

namespace pchekov {
namespace internal {

std::uint64_t Fnv1a(const void* data, std::size_t size) {
  const unsigned char* bytes = static_cast<const unsigned char*>(data);
  std::uint64_t hash = 14695981039346656037ull;
  for (std::size_t i = 0; i < size; ++i) hash = (hash ^ bytes[i]) * 1099511628211ull;
  return hash;
}

std::string Hex16(std::uint64_t value) { return fmt::format("{:016x}", value); }

}  // namespace internal
}  // namespace pchekov
