#pragma once
// How many intra-op threads to use when the user did not say: NE_THREADS, then OMP_NUM_THREADS,
// then every core. (Debian's LibTorch starts with one thread, so the CLI always sets a number.)
namespace ne {

// requested > 0 is returned as is; 0 means "default" as above. Malformed variables are ignored.
int resolve_threads(int requested);

}  // namespace ne
