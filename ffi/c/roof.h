/* The roof job of soapfilm's firmware example, in C: the same boundary loop, pin bed and
 * hashes, computed with the same float operations in the same order (compile with
 * -ffp-contract=off), so C and Rust give the same bits.
 *
 * The panel is W x D (1 x 1 here) with corner heights 0, 0.25, 0, 0.25 at (0,0), (W,0),
 * (W,D), (0,D); each edge's control polygon sags by 0.05 at its middle (a parabola). */
#ifndef SOAPFILM_ROOF_H
#define SOAPFILM_ROOF_H

#include <stdint.h>
#include <string.h>

#include "soapfilm.h"

/* Pins per side of the roof job's pin bed. */
#define ROOF_PINS 8

/* Point k of the boundary loop of the g x g roof (counter-clockwise from (0,0), first
 * along y = 0): corner heights bilinear along each edge, less the edge's sag. */
static inline void roof_point(uint32_t g, uint32_t k, float out[3]) {
    uint32_t i, j;
    if (k < g) { i = k; j = 0; }
    else if (k < 2 * g) { i = g; j = k - g; }
    else if (k < 3 * g) { i = g - (k - 2 * g); j = g; }
    else { i = 0; j = g - (k - 3 * g); }
    const float n = (float)g;
    const float x = (float)i / n, y = (float)j / n;
    const float h0 = 0.0f, h1 = 0.25f, h2 = 0.0f, h3 = 0.25f, sag = 0.05f;
    const float bilinear = (1.0f - y) * ((1.0f - x) * h0 + x * h1) + y * ((1.0f - x) * h3 + x * h2);
    const int on_x_edge = j == 0 || j == g, on_y_edge = i == 0 || i == g;
    float z = bilinear;
    if (on_x_edge && !on_y_edge) z = bilinear - 4.0f * sag * x * (1.0f - x);
    if (on_y_edge && !on_x_edge) z = bilinear - 4.0f * sag * y * (1.0f - y);
    out[0] = x * 1.0f;
    out[1] = y * 1.0f;
    out[2] = z;
}

/* The roof's loop (4 g points, 3 floats each, into `xyz`) and its job. */
static inline soapfilm_job_f32 roof_job(uint32_t g, float *xyz) {
    for (uint32_t k = 0; k < 4 * g; k++) roof_point(g, k, xyz + 3 * k);
    soapfilm_job_f32 job;
    job.points = xyz;
    job.point_count = 4 * g;
    job.corners[0] = 0;
    job.corners[1] = g;
    job.corners[2] = 2 * g;
    job.corners[3] = 3 * g;
    job.level = 0;
    job.options = soapfilm_options_default();
    return job;
}

/* The coordinate of pin k of `pins` along a side of length `len`: its cell's centre. */
static inline float roof_pin(uint32_t k, uint32_t pins, float len) {
    return ((float)k + 0.5f) / (float)pins * len;
}

/* FNV-1a over the little-endian bytes of `n` floats (the Rust firmware's pins hash). */
static inline uint64_t fnv_floats(const float *v, size_t n) {
    uint64_t h = 0xcbf29ce484222325ull;
    for (size_t i = 0; i < n; i++) {
        uint32_t bits;
        memcpy(&bits, &v[i], 4);
        for (int b = 0; b < 4; b++) {
            h ^= (bits >> (8 * b)) & 0xff;
            h *= 0x100000001b3ull;
        }
    }
    return h;
}

/* FNV-1a over the floats as little-endian doubles (soapfilm_summary.positions_hash). */
static inline uint64_t fnv_as_doubles(const float *v, size_t n) {
    uint64_t h = 0xcbf29ce484222325ull;
    for (size_t i = 0; i < n; i++) {
        double d = (double)v[i];
        uint64_t bits;
        memcpy(&bits, &d, 8);
        for (int b = 0; b < 8; b++) {
            h ^= (bits >> (8 * b)) & 0xff;
            h *= 0x100000001b3ull;
        }
    }
    return h;
}

#endif
