#pragma once
// Numeric precision of the forward passes (issue 30): fp32, or autocast-style mixed precision in
// bf16 (CPUs with AVX512-BF16 / AMX, and CUDA) or fp16 (CUDA only). Torch-free: the names and the
// CPU check; the autocast scope itself is models/autocast.h.
#include <string>

namespace ne {

enum class Precision { fp32, bf16, fp16 };

std::string precision_name(Precision p);     // "fp32" | "bf16" | "fp16"
Precision parse_precision(const std::string& s);  // ConfigError naming the valid values

// Whether this CPU has native bf16 instructions: an avx512_bf16 or amx_bf16 flag in
// /proc/cpuinfo (read once). NE_FORCE_NO_BF16=1 answers false (tests of the fallback).
bool cpu_has_bf16();

}  // namespace ne
