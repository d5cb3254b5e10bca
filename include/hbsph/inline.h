/* HBSPH_INLINE: a function inlined wherever it is called, so that arguments that are constants at the call
   (the dimension of HBSPH_DIM_DISPATCH, the rheology law of HBSPH_RHEOLOGY_DISPATCH) specialise its body;
   HBSPH_NOINLINE: a function kept out of line (its body would change the code generated around the call);
   HBSPH_INLINE_EXTERN: an inline definition of a function with external linkage (C11 6.7.4), inlined
   wherever it is called and with one address in every file: exactly one .c file provides its external
   definition by declaring it `extern inline` (the rheology laws, whose registry pointers the pair loops
   compare with them). */
#pragma once

#if defined(__GNUC__) || defined(__clang__)
  #define HBSPH_INLINE   static inline __attribute__((always_inline))
  #define HBSPH_NOINLINE __attribute__((noinline))
  #define HBSPH_INLINE_EXTERN inline __attribute__((always_inline))
#else
  #define HBSPH_INLINE static inline
  #define HBSPH_NOINLINE
  #define HBSPH_INLINE_EXTERN inline
#endif
