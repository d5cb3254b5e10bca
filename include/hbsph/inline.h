/* HBSPH_INLINE: a function inlined wherever it is called, so that arguments that are constants at the call
   (the dimension of HBSPH_DIM_DISPATCH, the rheology law of HBSPH_RHEOLOGY_DISPATCH) specialise its body;
   HBSPH_NOINLINE: a function kept out of line (its body would change the code generated around the call). */
#pragma once

#if defined(__GNUC__) || defined(__clang__)
  #define HBSPH_INLINE   static inline __attribute__((always_inline))
  #define HBSPH_NOINLINE __attribute__((noinline))
#else
  #define HBSPH_INLINE static inline
  #define HBSPH_NOINLINE
#endif
