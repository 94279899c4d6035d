// Private: the one hash of the library, 64-bit FNV-1a (offset basis 14695981039346656037,
// prime 1099511628211), for model, settings and file fingerprints in saved files.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace pchekov {
namespace internal {

// FNV-1a of `size` bytes at `data`.
std::uint64_t Fnv1a(const void* data, std::size_t size);
inline std::uint64_t Fnv1a(const std::string& bytes) { return Fnv1a(bytes.data(), bytes.size()); }

// `value` as 16 lowercase hex digits.
std::string Hex16(std::uint64_t value);

}  // namespace internal
}  // namespace pchekov
