// The fast path for x86-64 CPUs with AVX2 and FMA (compiled with -mavx2 -mfma; chosen at run time
// by step.cpp when the CPU has both). The code is step_fast.cpp's.
#define OSTEON_STEP_VARIANT step_fast_avx2
#include "step_fast.cpp"  // NOLINT(bugprone-suspicious-include)
