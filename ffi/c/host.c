/* The host check of soapfilm's C interface: solves the firmware's roof job in f32 (the
 * bits the Cortex-M firmware gives), sliced and in one call; a tilted plane in f64
 * (an analytic minimal surface), refined and with the loop rotated; and every error
 * code a caller can cause. Prints "c-host: ok" and exits 0 when all checks pass.
 *
 * Build: cc -std=c11 -ffp-contract=off -Iinclude ffi/c/host.c libsoapfilm_ffi.a -lm
 * (see ffi/check.sh). */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "roof.h"
#include "soapfilm.h"

static int failures = 0;

#define CHECK(cond, ...)                                        \
    do {                                                        \
        if (!(cond)) {                                          \
            fprintf(stderr, "c-host: %s:%d: ", __FILE__, __LINE__); \
            fprintf(stderr, __VA_ARGS__);                       \
            fprintf(stderr, "\n");                              \
            failures++;                                         \
        }                                                       \
    } while (0)

/* `got` must be status `want`. */
#define EXPECT(got, want)                                                              \
    do {                                                                               \
        soapfilm_status s_ = (got);                                                    \
        CHECK(s_ == (want), "%s: got %s, want %s", #got, soapfilm_status_name(s_),      \
              soapfilm_status_name(want));                                             \
    } while (0)

/* The bits the Rust firmware asserts for its built-in grid 6 job
 * (firmware-example/tests/expected.rs). */
#define ROOF6_HASH 0xf5bd47511414b44full
#define ROOF6_PINS_HASH 0xdfb6963f238a626bull
#define ROOF6_STEPS 3

/* A buffer aligned to 16 bytes (the size query asks for at most 8). */
static void *aligned_buffer(size_t bytes) { return aligned_alloc(16, (bytes + 15) / 16 * 16); }

/* Steps `ctx` with `work` units per call until it stops; the last status. */
static soapfilm_status run_f32(soapfilm_f32 *ctx, uint32_t work, uint64_t *calls) {
    soapfilm_status s;
    uint64_t n = 0;
    do {
        s = soapfilm_f32_step(ctx, work);
        n++;
    } while (s == SOAPFILM_RUNNING && n < 100000000);
    if (calls) *calls = n;
    return s;
}

static soapfilm_status run_f64(soapfilm_f64 *ctx, uint32_t work) {
    soapfilm_status s;
    do s = soapfilm_f64_step(ctx, work);
    while (s == SOAPFILM_RUNNING);
    return s;
}

/* The roof on grid g in f32 with `work` units per call: the summary, the pin-bed hash
 * and the control points' hash computed here. */
static void roof(uint32_t g, uint32_t work, soapfilm_summary *sum, uint64_t *pins_hash,
                 uint64_t *points_hash, uint64_t *calls) {
    float loop[3 * 4 * 64];
    soapfilm_job_f32 job = roof_job(g, loop);
    size_t bytes = 0, align = 0;
    EXPECT(soapfilm_f32_size(&job, &bytes, &align), SOAPFILM_OK);
    CHECK(align >= 4 && align <= 16 && bytes > 0, "size %zu align %zu", bytes, align);
    void *buf = aligned_buffer(bytes);
    soapfilm_f32 *ctx = NULL;
    EXPECT(soapfilm_f32_init(&job, buf, bytes, &ctx), SOAPFILM_OK);
    CHECK(ctx == buf, "the context is the buffer's start");
    EXPECT(run_f32(ctx, work, calls), SOAPFILM_CONVERGED);
    EXPECT(soapfilm_f32_step(ctx, work), SOAPFILM_CONVERGED); /* done is done */
    EXPECT(soapfilm_f32_summary(ctx, sum), SOAPFILM_OK);
    float pins[ROOF_PINS * ROOF_PINS];
    for (uint32_t r = 0; r < ROOF_PINS; r++)
        for (uint32_t c = 0; c < ROOF_PINS; c++)
            EXPECT(soapfilm_f32_height(ctx, roof_pin(c, ROOF_PINS, 1.0f), roof_pin(r, ROOF_PINS, 1.0f),
                                       &pins[r * ROOF_PINS + c]),
                   SOAPFILM_OK);
    *pins_hash = fnv_floats(pins, ROOF_PINS * ROOF_PINS);
    size_t count = 0;
    float *xyz = malloc(3 * sizeof(float) * sum->control_points);
    EXPECT(soapfilm_f32_control_points(ctx, xyz, sum->control_points, &count), SOAPFILM_OK);
    CHECK(count == sum->control_points, "count %zu", count);
    *points_hash = fnv_as_doubles(xyz, 3 * count);
    free(xyz);
    free(buf);
}

static void roof_gives_the_firmware_bits(void) {
    soapfilm_summary one, sliced, tiny;
    uint64_t pins1, pins2, pins3, pts1, pts2, pts3, calls1, calls2, calls3;
    roof(6, 1000000, &one, &pins1, &pts1, &calls1);
    CHECK(one.positions_hash == ROOF6_HASH, "hash %016llx", (unsigned long long)one.positions_hash);
    CHECK(pins1 == ROOF6_PINS_HASH, "pins hash %016llx", (unsigned long long)pins1);
    CHECK(pts1 == one.positions_hash, "control points hash here %016llx", (unsigned long long)pts1);
    CHECK(one.steps == ROOF6_STEPS && calls1 == 1, "steps %u calls %llu", one.steps,
          (unsigned long long)calls1);
    CHECK(one.grid_m == 6 && one.grid_n == 6 && one.control_points == 49 && one.faces == 72,
          "grid %ux%u", one.grid_m, one.grid_n);
    CHECK(one.area > 1.0 && one.area < 1.1 && one.max_abs_h > 0.0 && one.max_abs_h < 2.0,
          "area %g max|H| %g", one.area, one.max_abs_h);
    /* In slices: the same bits, more calls. */
    roof(6, 100, &sliced, &pins2, &pts2, &calls2);
    roof(6, 0, &tiny, &pins3, &pts3, &calls3);
    CHECK(sliced.positions_hash == ROOF6_HASH && pins2 == ROOF6_PINS_HASH, "sliced bits differ");
    CHECK(tiny.positions_hash == ROOF6_HASH && pins3 == ROOF6_PINS_HASH, "one item per call: bits differ");
    CHECK(calls3 > calls2 && calls2 > 1 && tiny.calls == calls3, "calls %llu %llu",
          (unsigned long long)calls2, (unsigned long long)calls3);
}

/* The loop of a tilted plane z = 0.3 x - 0.2 y + 0.1 over [0, 1.5] x [0, 1], m x n
 * segments, starting `start` points into the loop, in either direction. */
static void plane_loop(uint32_t m, uint32_t n, uint32_t start, int reverse, double *xyz,
                       uint32_t corners[4]) {
    uint32_t total = 2 * (m + n);
    for (uint32_t k = 0; k < total; k++) {
        double s, t;
        if (k < m) { s = (double)k / m; t = 0; }
        else if (k < m + n) { s = 1; t = (double)(k - m) / n; }
        else if (k < 2 * m + n) { s = 1 - (double)(k - m - n) / m; t = 1; }
        else { s = 0; t = 1 - (double)(k - 2 * m - n) / n; }
        uint32_t at = reverse ? (start + total - k) % total : (start + k) % total;
        xyz[3 * at] = 1.5 * s;
        xyz[3 * at + 1] = t;
        xyz[3 * at + 2] = 0.3 * 1.5 * s - 0.2 * t + 0.1;
    }
    uint32_t c[4] = {0, m, m + n, 2 * m + n};
    for (int i = 0; i < 4; i++)
        corners[i] = reverse ? (start + total - c[reverse ? (4 - i) % 4 : i]) % total : (start + c[i]) % total;
}

static void a_plane_is_its_own_minimal_surface(void) {
    for (int variant = 0; variant < 3; variant++) {
        double xyz[3 * 2 * (6 + 4)];
        soapfilm_job_f64 job;
        uint32_t start = variant == 0 ? 0 : 7;
        plane_loop(6, 4, start, variant == 2, xyz, job.corners);
        job.points = xyz;
        job.point_count = 2 * (6 + 4);
        job.level = variant == 0 ? 0 : 1;
        job.options = soapfilm_options_default();
        size_t bytes, align;
        EXPECT(soapfilm_f64_size(&job, &bytes, &align), SOAPFILM_OK);
        void *buf = aligned_buffer(bytes);
        soapfilm_f64 *ctx;
        EXPECT(soapfilm_f64_init(&job, buf, bytes, &ctx), SOAPFILM_OK);
        EXPECT(run_f64(ctx, 50), SOAPFILM_CONVERGED);
        soapfilm_summary s;
        EXPECT(soapfilm_f64_summary(ctx, &s), SOAPFILM_OK);
        /* Refined once in variants 1 and 2; the reversed loop's first side is the short one. */
        uint32_t f = variant == 0 ? 1 : 2, m = variant == 2 ? 4 : 6, n = variant == 2 ? 6 : 4;
        CHECK(s.grid_m == m * f && s.grid_n == n * f, "variant %d grid %ux%u", variant, s.grid_m, s.grid_n);
        /* The patch test: the minimal surface is the plane, up to the consistency error
         * of the quadrature on the graded sub-triangles at the panel's corners (about
         * 4e-7 in the control heights; the core's test a_plane_is_recovered_to_the_
         * corner_quadrature), which the tolerances below allow and no more. */
        double area = 1.5 * sqrt(1 + 0.3 * 0.3 + 0.2 * 0.2);
        CHECK(fabs(s.area - area) < 5e-6 * area && s.max_abs_h < 1e-4, "variant %d: area %.15g (%.15g) max|H| %g",
              variant, s.area, area, s.max_abs_h);
        for (int k = 0; k < 20; k++) {
            double x = 1.5 * (0.05 + 0.9 * ((k * 7) % 20) / 19.0), y = 0.05 + 0.9 * k / 19.0, z;
            EXPECT(soapfilm_f64_height(ctx, x, y, &z), SOAPFILM_OK);
            CHECK(fabs(z - (0.3 * x - 0.2 * y + 0.1)) < 1e-6, "variant %d: z(%g, %g) = %.17g", variant, x, y, z);
        }
        soapfilm_limit_f64 p;
        EXPECT(soapfilm_f64_limit(ctx, 5, 0.25, 0.5, &p), SOAPFILM_OK);
        double nz = 1.0 / sqrt(1 + 0.09 + 0.04);
        CHECK(fabs(fabs(p.normal[2]) - nz) < 1e-6 && fabs(p.mean_curvature) < 1e-4 && !p.singular,
              "variant %d: normal z %g H %g", variant, p.normal[2], p.mean_curvature);
        CHECK(fabs(p.position[2] - (0.3 * p.position[0] - 0.2 * p.position[1] + 0.1)) < 1e-6,
              "variant %d: limit point %g off the plane", variant,
              p.position[2] - (0.3 * p.position[0] - 0.2 * p.position[1] + 0.1));
        /* A panel corner is singular: the normal is exact, the curvature undefined. */
        EXPECT(soapfilm_f64_limit(ctx, 0, 0.0, 0.0, &p), SOAPFILM_OK);
        CHECK(p.singular == 1 && isnan(p.mean_curvature) && fabs(fabs(p.normal[2]) - nz) < 1e-6,
              "corner: singular %u H %g", p.singular, p.mean_curvature);
        free(buf);
    }
}

/* A good f32 job on grid 6 (its loop in `xyz`). */
static soapfilm_job_f32 good(float *xyz) { return roof_job(6, xyz); }

/* init of `job` in a fresh, large buffer: the status (the buffer is freed). */
static soapfilm_status init_status(const soapfilm_job_f32 *job) {
    void *buf = aligned_buffer(1 << 20);
    soapfilm_f32 *ctx;
    soapfilm_status s = soapfilm_f32_init(job, buf, 1 << 20, &ctx);
    free(buf);
    return s;
}

/* The size query and init must both give `want` for `job`. */
#define EXPECT_JOB(job, want)                                       \
    do {                                                            \
        size_t b_, a_;                                              \
        EXPECT(soapfilm_f32_size(&(job), &b_, &a_), want);          \
        EXPECT(init_status(&(job)), want);                          \
    } while (0)

static void every_error_is_a_code(void) {
    float xyz[3 * 24];
    soapfilm_job_f32 job = good(xyz);
    size_t bytes, align;
    EXPECT(soapfilm_f32_size(&job, &bytes, &align), SOAPFILM_OK);

    /* NULL pointers. */
    EXPECT(soapfilm_f32_size(NULL, &bytes, &align), SOAPFILM_ERROR_NULL_POINTER);
    EXPECT(soapfilm_f32_size(&job, NULL, &align), SOAPFILM_ERROR_NULL_POINTER);
    EXPECT(soapfilm_f32_size(&job, &bytes, NULL), SOAPFILM_ERROR_NULL_POINTER);
    soapfilm_job_f32 j = job;
    j.points = NULL;
    EXPECT_JOB(j, SOAPFILM_ERROR_NULL_POINTER);
    void *buf = aligned_buffer(bytes + 64);
    soapfilm_f32 *ctx = NULL;
    EXPECT(soapfilm_f32_init(NULL, buf, bytes, &ctx), SOAPFILM_ERROR_NULL_POINTER);
    EXPECT(soapfilm_f32_init(&job, NULL, bytes, &ctx), SOAPFILM_ERROR_NULL_POINTER);
    EXPECT(soapfilm_f32_init(&job, buf, bytes, NULL), SOAPFILM_ERROR_NULL_POINTER);
    EXPECT(soapfilm_f32_step(NULL, 10), SOAPFILM_ERROR_NULL_POINTER);
    EXPECT(soapfilm_f64_step(NULL, 10), SOAPFILM_ERROR_NULL_POINTER);
    EXPECT(soapfilm_f32_progress(NULL, NULL), SOAPFILM_ERROR_NULL_POINTER);
    EXPECT(soapfilm_f32_summary(NULL, NULL), SOAPFILM_ERROR_NULL_POINTER);

    /* Buffers too small or misaligned. */
    EXPECT(soapfilm_f32_init(&job, buf, bytes - 1, &ctx), SOAPFILM_ERROR_BUFFER_TOO_SMALL);
    EXPECT(soapfilm_f32_init(&job, buf, 0, &ctx), SOAPFILM_ERROR_BUFFER_TOO_SMALL);
    EXPECT(soapfilm_f32_init(&job, (char *)buf + 4, bytes, &ctx), SOAPFILM_ERROR_MISALIGNED);
    EXPECT(soapfilm_f32_init(&job, (char *)buf + 1, bytes, &ctx), SOAPFILM_ERROR_MISALIGNED);
    {
        unsigned char raw[3 * 24 * 4 + 4];
        float *odd = (float *)(void *)(raw + 1);
        j = job;
        j.points = odd;
        EXPECT_JOB(j, SOAPFILM_ERROR_MISALIGNED);
        unsigned char jraw[sizeof(soapfilm_job_f32) + 8];
        memcpy(jraw + 1, &job, sizeof job);
        EXPECT(soapfilm_f32_size((const soapfilm_job_f32 *)(void *)(jraw + 1), &bytes, &align),
               SOAPFILM_ERROR_MISALIGNED);
    }

    /* NaN and infinite coordinates. */
    float bad[3 * 24];
    memcpy(bad, xyz, sizeof bad);
    bad[3 * 7 + 2] = NAN;
    j = job;
    j.points = bad;
    EXPECT_JOB(j, SOAPFILM_ERROR_NOT_FINITE);
    bad[3 * 7 + 2] = xyz[3 * 7 + 2];
    bad[3 * 20] = -INFINITY;
    EXPECT_JOB(j, SOAPFILM_ERROR_NOT_FINITE);

    /* Loops too short: too few points, or a side of one segment. */
    j = job;
    j.point_count = 7;
    EXPECT_JOB(j, SOAPFILM_ERROR_LOOP_TOO_SHORT);
    j = job;
    j.point_count = 0;
    EXPECT_JOB(j, SOAPFILM_ERROR_LOOP_TOO_SHORT);
    j = job;
    j.corners[0] = 0; j.corners[1] = 1; j.corners[2] = 12; j.corners[3] = 13;
    EXPECT_JOB(j, SOAPFILM_ERROR_LOOP_TOO_SHORT);

    /* Corners out of range, or not in loop order. */
    j = job;
    j.corners[3] = 24;
    EXPECT_JOB(j, SOAPFILM_ERROR_CORNER_OUT_OF_RANGE);
    j.corners[3] = 0xffffffffu;
    EXPECT_JOB(j, SOAPFILM_ERROR_CORNER_OUT_OF_RANGE);
    j = job;
    j.corners[1] = 12; j.corners[2] = 6;
    EXPECT_JOB(j, SOAPFILM_ERROR_CORNERS_OUT_OF_ORDER);
    j = job;
    j.corners[1] = 0;
    EXPECT_JOB(j, SOAPFILM_ERROR_CORNERS_OUT_OF_ORDER);
    /* Rotated corners are fine (the loop may start anywhere). */
    j = job;
    j.corners[0] = 6; j.corners[1] = 12; j.corners[2] = 18; j.corners[3] = 0;
    EXPECT_JOB(j, SOAPFILM_OK);

    /* Opposite sides unequal; a thin non-square grid; too large. */
    j = job;
    j.corners[3] = 17;
    EXPECT_JOB(j, SOAPFILM_ERROR_SIDES_UNEQUAL);
    j = job;
    j.corners[0] = 0; j.corners[1] = 2; j.corners[2] = 12; j.corners[3] = 14; /* 2 x 10 */
    EXPECT_JOB(j, SOAPFILM_ERROR_UNSUPPORTED_GRID);
    j = job;
    j.level = SOAPFILM_MAX_LEVEL + 1;
    EXPECT_JOB(j, SOAPFILM_ERROR_TOO_LARGE);
    j.level = SOAPFILM_MAX_LEVEL; /* 384 x 384: more vertices than 16-bit indices hold */
    EXPECT_JOB(j, SOAPFILM_ERROR_TOO_LARGE);
    j = job;
    j.point_count = SOAPFILM_MAX_POINTS + 1; /* rejected before the points are read */
    EXPECT_JOB(j, SOAPFILM_ERROR_TOO_LARGE);

    /* Options. */
    const double nan = NAN;
    double tols[] = {0.0, -1e-5, nan, INFINITY};
    for (int k = 0; k < 4; k++) {
        j = job;
        j.options.tolerance = tols[k];
        EXPECT_JOB(j, SOAPFILM_ERROR_BAD_OPTION);
        j = job;
        j.options.cg_tolerance = tols[k];
        EXPECT_JOB(j, SOAPFILM_ERROR_BAD_OPTION);
    }
    j = job;
    j.options.cg_tolerance = 1.0;
    EXPECT_JOB(j, SOAPFILM_ERROR_BAD_OPTION);
    j = job;
    j.options.max_steps = 0;
    EXPECT_JOB(j, SOAPFILM_ERROR_BAD_OPTION);
    j = job;
    j.options.cg_max_iterations = 0;
    EXPECT_JOB(j, SOAPFILM_ERROR_BAD_OPTION);

    /* Calls in the wrong order: before init, results before converging, the wrong type,
     * a moved buffer. */
    memset(buf, 0, bytes);
    ctx = buf;
    EXPECT(soapfilm_f32_step(ctx, 10), SOAPFILM_ERROR_NOT_INITIALIZED);
    EXPECT(soapfilm_f32_step((soapfilm_f32 *)(void *)((char *)buf + 2), 10), SOAPFILM_ERROR_MISALIGNED);
    EXPECT(soapfilm_f32_init(&job, buf, bytes, &ctx), SOAPFILM_OK);
    soapfilm_summary sum;
    float z;
    soapfilm_limit_f32 p;
    size_t count;
    float pts[3 * 49];
    EXPECT(soapfilm_f32_summary(ctx, &sum), SOAPFILM_ERROR_NOT_SOLVED);
    EXPECT(soapfilm_f32_height(ctx, 0.5f, 0.5f, &z), SOAPFILM_ERROR_NOT_SOLVED);
    EXPECT(soapfilm_f32_limit(ctx, 0, 0.2f, 0.2f, &p), SOAPFILM_ERROR_NOT_SOLVED);
    EXPECT(soapfilm_f32_control_points(ctx, pts, 49, &count), SOAPFILM_ERROR_NOT_SOLVED);
    soapfilm_progress pr;
    EXPECT(soapfilm_f32_progress(ctx, &pr), SOAPFILM_OK);
    CHECK(pr.phase == SOAPFILM_PHASE_MESH && pr.steps == 0 && pr.calls == 0, "phase %u", pr.phase);
    EXPECT(soapfilm_f64_step((soapfilm_f64 *)(void *)ctx, 10), SOAPFILM_ERROR_NOT_INITIALIZED);
    void *copy = aligned_buffer(bytes);
    memcpy(copy, buf, bytes);
    EXPECT(soapfilm_f32_step((soapfilm_f32 *)copy, 10), SOAPFILM_ERROR_MOVED);
    free(copy);
    EXPECT(soapfilm_f32_step(ctx, 10), SOAPFILM_RUNNING);
    EXPECT(run_f32(ctx, 300, NULL), SOAPFILM_CONVERGED);
    EXPECT(soapfilm_f32_progress(ctx, &pr), SOAPFILM_OK);
    CHECK(pr.phase == SOAPFILM_PHASE_DONE && pr.steps == ROOF6_STEPS, "phase %u steps %u", pr.phase, pr.steps);

    /* Results: outputs NULL, misaligned or short; out-of-range faces and parameters;
     * points off the panel; NaN arguments. */
    EXPECT(soapfilm_f32_summary(ctx, NULL), SOAPFILM_ERROR_NULL_POINTER);
    EXPECT(soapfilm_f32_height(ctx, 0.5f, 0.5f, NULL), SOAPFILM_ERROR_NULL_POINTER);
    EXPECT(soapfilm_f32_limit(ctx, 0, 0.2f, 0.2f, NULL), SOAPFILM_ERROR_NULL_POINTER);
    EXPECT(soapfilm_f32_control_points(ctx, NULL, 49, &count), SOAPFILM_ERROR_NULL_POINTER);
    EXPECT(soapfilm_f32_control_points(ctx, pts, 49, NULL), SOAPFILM_ERROR_NULL_POINTER);
    EXPECT(soapfilm_f32_control_points(ctx, (float *)(void *)((char *)pts + 1), 48, &count),
           SOAPFILM_ERROR_MISALIGNED);
    count = 0;
    EXPECT(soapfilm_f32_control_points(ctx, pts, 48, &count), SOAPFILM_ERROR_BUFFER_TOO_SMALL);
    CHECK(count == 49, "count %zu", count);
    EXPECT(soapfilm_f32_control_points(ctx, pts, 49, &count), SOAPFILM_OK);
    EXPECT(soapfilm_f32_limit(ctx, 72, 0.2f, 0.2f, &p), SOAPFILM_ERROR_OUT_OF_RANGE);
    EXPECT(soapfilm_f32_limit(ctx, 3, -0.1f, 0.2f, &p), SOAPFILM_ERROR_OUT_OF_RANGE);
    EXPECT(soapfilm_f32_limit(ctx, 3, 0.7f, 0.7f, &p), SOAPFILM_ERROR_OUT_OF_RANGE);
    EXPECT(soapfilm_f32_limit(ctx, 3, NAN, 0.2f, &p), SOAPFILM_ERROR_NOT_FINITE);
    EXPECT(soapfilm_f32_limit(ctx, 3, 0.2f, 0.2f, &p), SOAPFILM_OK);
    EXPECT(soapfilm_f32_height(ctx, 2.0f, 0.5f, &z), SOAPFILM_ERROR_NO_POINT);
    EXPECT(soapfilm_f32_height(ctx, 0.5f, NAN, &z), SOAPFILM_ERROR_NOT_FINITE);
    EXPECT(soapfilm_f32_height(ctx, 0.5f, INFINITY, &z), SOAPFILM_ERROR_NOT_FINITE);

    /* A solve that runs out of steps stays failed; so does a surface that is not a graph. */
    j = job;
    j.options.max_steps = 1;
    EXPECT(soapfilm_f32_init(&j, buf, bytes, &ctx), SOAPFILM_OK);
    EXPECT(run_f32(ctx, 1000, NULL), SOAPFILM_ERROR_NOT_CONVERGED);
    EXPECT(soapfilm_f32_step(ctx, 1000), SOAPFILM_ERROR_NOT_CONVERGED);
    EXPECT(soapfilm_f32_progress(ctx, &pr), SOAPFILM_OK);
    CHECK(pr.phase == SOAPFILM_PHASE_FAILED && pr.steps == 1, "phase %u steps %u", pr.phase, pr.steps);
    EXPECT(soapfilm_f32_summary(ctx, &sum), SOAPFILM_ERROR_NOT_SOLVED);
    /* A loop folded over itself: the side from corner 2 to corner 3 runs at x = 2,
     * beyond the side from corner 1 to corner 2. */
    memcpy(bad, xyz, sizeof bad);
    for (int k = 12; k <= 18; k++) bad[3 * k] = 2.0f - bad[3 * k];
    j = job;
    j.points = bad;
    EXPECT(soapfilm_f32_init(&j, buf, bytes, &ctx), SOAPFILM_OK);
    EXPECT(run_f32(ctx, 1000, NULL), SOAPFILM_ERROR_NOT_A_GRAPH);
    /* Every point over one spot of the plane: no tangent plane anywhere. */
    for (int k = 0; k < 24; k++) { bad[3 * k] = 0.5f; bad[3 * k + 1] = 0.5f; }
    EXPECT(soapfilm_f32_init(&j, buf, bytes, &ctx), SOAPFILM_OK);
    EXPECT(run_f32(ctx, 1000, NULL), SOAPFILM_ERROR_DEGENERATE);
    free(buf);

    /* Names and messages: every code has its own, unknown values get a fallback. */
    for (int32_t a = -21; a <= 2; a++) {
        const char *n = soapfilm_status_name(a);
        CHECK(n && strncmp(n, "SOAPFILM_", 9) == 0 && strcmp(n, "SOAPFILM_UNKNOWN_STATUS") != 0, "name of %d", a);
        CHECK((a < 0) == (strstr(n, "_ERROR_") != NULL), "%s", n);
        CHECK(strlen(soapfilm_status_message(a)) > 4, "message of %d", a);
        for (int32_t b = a + 1; b <= 2; b++) CHECK(strcmp(n, soapfilm_status_name(b)) != 0, "%d %d", a, b);
    }
    CHECK(strcmp(soapfilm_status_name(3), "SOAPFILM_UNKNOWN_STATUS") == 0, "3");
    CHECK(strcmp(soapfilm_status_name(-22), "SOAPFILM_UNKNOWN_STATUS") == 0, "-22");
    CHECK(strcmp(soapfilm_status_name(SOAPFILM_ERROR_MOVED), "SOAPFILM_ERROR_MOVED") == 0, "moved");
}

int main(void) {
    roof_gives_the_firmware_bits();
    a_plane_is_its_own_minimal_surface();
    every_error_is_a_code();
    if (failures) {
        fprintf(stderr, "c-host: %d check(s) failed\n", failures);
        return 1;
    }
    printf("c-host: ok\n");
    return 0;
}
