#pragma once
// The sizes a zip archive's directory declares for a member, checked before anything is allocated
// from them (npz datasets, torch.save checkpoints): a member cannot hold more compressed bytes than
// the archive, nor more bytes than its compressed bytes (stored) or deflate's maximal ratio of
// 1032:1 of them, whatever it declares.
#include <cstdint>
#include <string>

namespace ne {

// What is wrong with the declared sizes, or "" when they are possible. `stored`: compression
// method "store" (else deflate).
std::string zip_member_size_problem(bool stored, std::uint64_t comp_size, std::uint64_t size, std::uint64_t archive_bytes);

}  // namespace ne
