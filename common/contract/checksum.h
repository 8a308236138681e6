#pragma once
// The contract's checksums (docs/port-contract.md §16): a golden file's pixels as the manifest lists them.
#include <cstddef>
#include <cstdint>
#include <string>

#include "common/core/hash.h"
#include "common/core/image.h"

namespace rsmref {

// FNV-1a 64 over the pixel data as little-endian float32 bits, channels in name order, pixels row-major:
// independent of the channel order in the file and of half/float storage (a half widens exactly to float).
std::string pixelChecksum(const Image& image);
// FNV-1a 64 of bytes, as 16 hex digits.
std::string fnv1a64Hex(const void* data, size_t size, uint64_t seed = kFnv1a64Offset);

}  // namespace rsmref
