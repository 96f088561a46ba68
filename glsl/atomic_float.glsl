// Adds `value` to the float at `index` of the array at `address`: one atomic where the device has
// float atomics (the `atomic_float` variants of the shaders that add floats, chosen when the device
// reports shaderBufferFloat32AtomicAdd), else a compare-and-swap loop that gives up after
// ATOMIC_FLOAT_ATTEMPTS tries under contention and returns false: the caller counts the lost
// addition (a lost weight is reported, never silent). Twin: guide::grid::add_f32 (which never gives up).
#ifndef ATOMIC_FLOAT_GLSL
#define ATOMIC_FLOAT_GLSL

#extension GL_EXT_buffer_reference : require
#extension GL_EXT_buffer_reference_uvec2 : require

#ifdef ATOMIC_FLOAT
#extension GL_EXT_shader_atomic_float : require
layout(buffer_reference, std430, buffer_reference_align = 4) buffer AtomicFloats { float f[]; };
bool atomic_add_float(uvec2 address, uint index, float value) {
    atomicAdd(AtomicFloats(address).f[index], value);
    return true;
}
// Defines `bool NAME_(uint index, float value)`, the same addition into ARRAY_, the float array of
// a storage binding (declared as floats with ATOMIC_FLOAT, as uints without).
#define ATOMIC_ADD_FLOAT_AT(NAME_, ARRAY_)        \
    bool NAME_(uint index, float value) {         \
        atomicAdd(ARRAY_[index], value);          \
        return true;                              \
    }
#else
#ifndef ATOMIC_FLOAT_ATTEMPTS
#define ATOMIC_FLOAT_ATTEMPTS 64u
#endif
// The compare-and-swap loop on the word WORD_, returning from the function it is in.
#define ATOMIC_FLOAT_CAS_LOOP(WORD_, VALUE_)                                                           \
    uint old = WORD_;                                                                                  \
    for (uint attempt = 0u; attempt < ATOMIC_FLOAT_ATTEMPTS; ++attempt) {                              \
        uint expected = old;                                                                           \
        old = atomicCompSwap(WORD_, expected, floatBitsToUint(uintBitsToFloat(expected) + (VALUE_)));  \
        if (old == expected) return true;                                                              \
    }                                                                                                  \
    return false;
layout(buffer_reference, std430, buffer_reference_align = 4) buffer AtomicFloatWords { uint u[]; };
bool atomic_add_float(uvec2 address, uint index, float value) {
    AtomicFloatWords words = AtomicFloatWords(address);
    ATOMIC_FLOAT_CAS_LOOP(words.u[index], value)
}
#define ATOMIC_ADD_FLOAT_AT(NAME_, ARRAY_) \
    bool NAME_(uint index, float value) { ATOMIC_FLOAT_CAS_LOOP(ARRAY_[index], value) }
#endif

#endif
