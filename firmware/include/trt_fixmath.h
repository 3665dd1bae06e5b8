/*
 * trt_fixmath.h - small exact integer helpers of the fixed-point pipeline (core internal).
 *
 * On the AVR the 16x16 -> 32 bit products use the hardware multiplier inline (muls / mulsu /
 * mul, AVR201 style, ~20 cycles) instead of libgcc's __mulhisi3 / __mulsi3 calls (~60-120
 * cycles), and variable shifts move whole bytes first. Every helper returns exactly what the C
 * expression in its comment returns (the host build uses that expression), so results are
 * bit-identical between the AVR and the host libraries.
 */
#ifndef TRT_FIXMATH_H
#define TRT_FIXMATH_H

#include <stdint.h>

/* acc + a * b (a, b signed 16 bit) */
static inline __attribute__((always_inline)) int32_t trt_mac16(int32_t acc, int16_t a, int16_t b)
{
#if defined(__AVR__)
    uint8_t z;
    __asm__("clr %[z]\n\t"
            "muls %B[a], %B[b]\n\t"
            "add %C[acc], r0\n\t"
            "adc %D[acc], r1\n\t"
            "mul %A[a], %A[b]\n\t"
            "add %A[acc], r0\n\t"
            "adc %B[acc], r1\n\t"
            "adc %C[acc], %[z]\n\t"
            "adc %D[acc], %[z]\n\t"
            "mulsu %B[a], %A[b]\n\t"
            "sbc %D[acc], %[z]\n\t"
            "add %B[acc], r0\n\t"
            "adc %C[acc], r1\n\t"
            "adc %D[acc], %[z]\n\t"
            "mulsu %B[b], %A[a]\n\t"
            "sbc %D[acc], %[z]\n\t"
            "add %B[acc], r0\n\t"
            "adc %C[acc], r1\n\t"
            "adc %D[acc], %[z]\n\t"
            "clr __zero_reg__"
            : [acc] "+r"(acc), [z] "=&r"(z)
            : [a] "a"(a), [b] "a"(b));
    return acc;
#else
    return acc + (int32_t)a * b;
#endif
}

/* (int32_t)a * b, a unsigned 16 bit, b signed 16 bit (|result| < 2^31) */
static inline __attribute__((always_inline)) int32_t trt_mulsu16(uint16_t a, int16_t b)
{
#if defined(__AVR__)
    int32_t r;
    uint8_t z;
    __asm__("clr %[z]\n\t"
            "mul %A[a], %A[b]\n\t"
            "movw %A[r], r0\n\t"
            "mulsu %B[b], %B[a]\n\t"
            "movw %C[r], r0\n\t"
            "mul %B[a], %A[b]\n\t"
            "add %B[r], r0\n\t"
            "adc %C[r], r1\n\t"
            "adc %D[r], %[z]\n\t"
            "mulsu %B[b], %A[a]\n\t"
            "sbc %D[r], %[z]\n\t"
            "add %B[r], r0\n\t"
            "adc %C[r], r1\n\t"
            "adc %D[r], %[z]\n\t"
            "clr __zero_reg__"
            : [r] "=&r"(r), [z] "=&r"(z)
            : [a] "a"(a), [b] "a"(b));
    return r;
#else
    return (int32_t)a * b;
#endif
}

/* (a * b) >> 16 (floor), a int32, b int16: (int16)(a >> 16) * b + (((uint16)a * b) >> 16) */
static inline __attribute__((always_inline)) int32_t trt_mul16(int32_t a, int16_t b)
{
    int32_t hi = trt_mac16(0, (int16_t)(a >> 16), b);
    int32_t lo = trt_mulsu16((uint16_t)a, b);
    return hi + (lo >> 16);
}

/* (a * b) >> 16 (floor), a int32, b unsigned 16 bit */
static inline __attribute__((always_inline)) int32_t trt_mul16u(int32_t a, uint16_t b)
{
    int32_t hi = trt_mulsu16(b, (int16_t)(a >> 16));
    uint32_t lo = (uint32_t)(uint16_t)a * b;
    return hi + (int32_t)(lo >> 16);
}

/* v >> 8 (arithmetic) as three byte moves and a sign byte. In C, gcc merges a byte shift
 * with the bit shifts that follow into one constant shift, which -Os emits as a bit loop. */
static inline __attribute__((always_inline)) int32_t trt_asr8(int32_t v)
{
#if defined(__AVR__)
    __asm__("mov %A0, %B0\n\t"
            "mov %B0, %C0\n\t"
            "mov %C0, %D0\n\t"
            "clr %D0\n\t"
            "sbrc %C0, 7\n\t"
            "com %D0"
            : "+r"(v));
    return v;
#else
    return v >> 8;
#endif
}

/* v << 8 as three byte moves (gcc -Os emits constant 32-bit shifts as bit loops) */
static inline __attribute__((always_inline)) int32_t trt_asl8(int32_t v)
{
#if defined(__AVR__)
    __asm__("mov %D0, %C0\n\t"
            "mov %C0, %B0\n\t"
            "mov %B0, %A0\n\t"
            "clr %A0"
            : "+r"(v));
    return v;
#else
    return (int32_t)((uint32_t)v << 8);
#endif
}

/* v >> n (arithmetic, floor), 0 <= n <= 31: whole bytes as register moves, then bits */
static inline __attribute__((always_inline)) int32_t trt_asr32(int32_t v, uint8_t n)
{
    if (n >= 16) {
        v = trt_asr8(trt_asr8(v));
        n -= 16;
    }
    if (n >= 8) {
        v = trt_asr8(v);
        n -= 8;
    }
    while (n--)
        v >>= 1;
    return v;
}

/* (v + 2^(n-1)) >> n (round half up), 1 <= n <= 31, without forming v + 2^(n-1) (no overflow):
 * with q = v >> (n-1), floor((v + 2^(n-1)) / 2^n) = (q + 1) >> 1 */
static inline __attribute__((always_inline)) int32_t trt_rshr32(int32_t v, uint8_t n)
{
    return (trt_asr32(v, (uint8_t)(n - 1)) + 1) >> 1;
}

#endif /* TRT_FIXMATH_H */
