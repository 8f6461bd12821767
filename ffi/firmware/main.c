/* The C firmware: the roof job of soapfilm's Rust firmware, solved through the C
 * interface in a PLC-style loop, one bounded soapfilm_f32_step per simulated scan cycle,
 * then one pin of the pin bed per cycle. On QEMU's mps2-an386 (Cortex-M4F) it prints
 *
 *   c-firmware: grid G hash H cycles N max_cycle_instructions M
 *
 * (H: the control points' hash, as the Rust firmware's summary prints it) and a line of
 * details (the pins' hash, steps, memory, the instructions of each kind of call). The
 * same job is solved once more in a single call, to measure what slicing costs.
 *
 * Build: see ffi/check.sh (GRID and WORK_LIMIT are -D options; -DTRACE prints each
 * step call's phase and instructions, which is how the core's cost estimates were
 * calibrated: docs/experiments/time-slicing.md). */
#include <stdint.h>
#include <string.h>

#include "board.h"
#include "roof.h"
#include "soapfilm.h"

#ifndef GRID
#define GRID 16
#endif
/* Work per scan cycle, in thousands of estimated instructions. */
#ifndef WORK_LIMIT
#define WORK_LIMIT 400
#endif
#ifndef BUFFER_BYTES
#define BUFFER_BYTES (96 * 1024)
#endif

static uint64_t buffer[BUFFER_BYTES / 8];
static float loop_points[3 * 4 * GRID];
static float pins[ROOF_PINS * ROOF_PINS];

/* A line being written. */
static char line[256];
static size_t at;

static void put(const char *s) {
    while (*s && at + 1 < sizeof line) line[at++] = *s++;
    line[at] = 0;
}
static void put_u64(uint64_t v) {
    char d[21];
    int n = 0;
    do d[n++] = (char)('0' + v % 10);
    while ((v /= 10) != 0);
    while (n) {
        char c[2] = {d[--n], 0};
        put(c);
    }
}
static void put_hex(uint64_t v) {
    for (int i = 15; i >= 0; i--) {
        char c[2] = {"0123456789abcdef"[(v >> (4 * i)) & 0xf], 0};
        put(c);
    }
}
static void end_line(void) {
    put("\n");
    board_write(line);
    at = 0;
    line[0] = 0;
}
static int fail(const char *what, soapfilm_status s) {
    put("c-firmware: ");
    put(what);
    put(": ");
    put(soapfilm_status_name(s));
    put(" (");
    put(soapfilm_status_message(s));
    put(")");
    end_line();
    return 1;
}

/* The largest instruction count of one call, per kind of call. */
static uint64_t max_init, max_step, max_pin, max_other;
static uint64_t total;

#define TIMED(max, call)                                   \
    ({                                                     \
        uint32_t t0_ = board_ticks();                      \
        soapfilm_status s_ = (call);                       \
        uint64_t n_ = board_instructions(t0_, board_ticks()); \
        if (n_ > (max)) (max) = n_;                        \
        total += n_;                                       \
        s_;                                                \
    })

int main(void) {
    soapfilm_job_f32 job = roof_job(GRID, loop_points);
    size_t bytes = 0, align = 0;
    soapfilm_status s = TIMED(max_other, soapfilm_f32_size(&job, &bytes, &align));
    if (s != SOAPFILM_OK) return fail("size", s);
    if (bytes > sizeof buffer || align > 8) {
        put("c-firmware: the job needs ");
        put_u64(bytes);
        put(" bytes, the firmware has ");
        put_u64(sizeof buffer);
        end_line();
        return 1;
    }
    soapfilm_f32 *ctx = 0;
    s = TIMED(max_init, soapfilm_f32_init(&job, buffer, sizeof buffer, &ctx));
    if (s != SOAPFILM_OK) return fail("init", s);

    /* The PLC loop: one bounded step per scan cycle until the surface is solved. */
    uint64_t cycles = 1; /* the init's */
    uint64_t phase_calls[6] = {0}, phase_instructions[6] = {0}, phase_max[6] = {0};
    do {
        soapfilm_progress pr;
        soapfilm_f32_progress(ctx, &pr);
        uint64_t before = total;
        s = TIMED(max_step, soapfilm_f32_step(ctx, WORK_LIMIT));
        uint32_t ph = pr.phase < 6 ? pr.phase : 5;
        phase_calls[ph]++;
        phase_instructions[ph] += total - before;
        if (total - before > phase_max[ph]) phase_max[ph] = total - before;
#ifdef TRACE
        put("trace ");
        put_u64(ph);
        put(" ");
        put_u64(total - before);
        end_line();
#endif
        cycles++;
    } while (s == SOAPFILM_RUNNING);
    if (s != SOAPFILM_CONVERGED) return fail("step", s);
    uint64_t solve_instructions = total;
    /* Then one pin per scan cycle. */
    for (uint32_t r = 0; r < ROOF_PINS; r++)
        for (uint32_t c = 0; c < ROOF_PINS; c++) {
            float x = roof_pin(c, ROOF_PINS, 1.0f), y = roof_pin(r, ROOF_PINS, 1.0f);
            s = TIMED(max_pin, soapfilm_f32_height(ctx, x, y, &pins[r * ROOF_PINS + c]));
            cycles++;
            if (s != SOAPFILM_OK) return fail("height", s);
        }
    soapfilm_summary sum;
    s = TIMED(max_other, soapfilm_f32_summary(ctx, &sum));
    if (s != SOAPFILM_OK) return fail("summary", s);
    /* The control points' hash computed here from the accessor must be the summary's. */
    static float xyz[3 * (GRID + 1) * (GRID + 1)];
    size_t count = 0;
    s = TIMED(max_other, soapfilm_f32_control_points(ctx, xyz, (GRID + 1) * (GRID + 1), &count));
    if (s != SOAPFILM_OK) return fail("control points", s);
    if (fnv_as_doubles(xyz, 3 * count) != sum.positions_hash) {
        put("c-firmware: the control points do not hash to the summary's hash");
        end_line();
        return 1;
    }
    uint64_t max_cycle = max_init > max_step ? max_init : max_step;
    if (max_pin > max_cycle) max_cycle = max_pin;
    size_t stack = board_stack_peak();

    /* The same job in one call: the cost of slicing is the difference. */
    total = 0;
    uint64_t one_max = 0;
    s = TIMED(one_max, soapfilm_f32_init(&job, buffer, sizeof buffer, &ctx));
    if (s != SOAPFILM_OK) return fail("init (one call)", s);
    s = TIMED(one_max, soapfilm_f32_step(ctx, 0xffffffffu));
    if (s != SOAPFILM_CONVERGED) return fail("step (one call)", s);
    uint64_t one_call = total;
    soapfilm_summary one;
    if (soapfilm_f32_summary(ctx, &one) != SOAPFILM_OK || one.positions_hash != sum.positions_hash) {
        put("c-firmware: the one-call solve ends on other bits");
        end_line();
        return 1;
    }

    put("c-firmware: grid ");
    put_u64(GRID);
    put(" hash ");
    put_hex(sum.positions_hash);
    put(" cycles ");
    put_u64(cycles);
    put(" max_cycle_instructions ");
    put_u64(max_cycle);
    end_line();
    put("c-firmware-detail: pins_hash ");
    put_hex(fnv_floats(pins, ROOF_PINS * ROOF_PINS));
    put(" steps ");
    put_u64(sum.steps);
    put(" step_calls ");
    put_u64(sum.calls);
    put(" work_limit ");
    put_u64(WORK_LIMIT);
    put(" buffer_bytes ");
    put_u64(bytes);
    put(" static_ram ");
    put_u64(board_static_ram());
    put(" stack_peak ");
    put_u64(stack);
    put(" flash ");
    put_u64(board_flash());
    end_line();
    put("c-firmware-detail: max_init ");
    put_u64(max_init);
    put(" max_step ");
    put_u64(max_step);
    put(" max_pin ");
    put_u64(max_pin);
    put(" solve_sliced ");
    put_u64(solve_instructions);
    put(" solve_one_call ");
    put_u64(one_call);
    end_line();
    static const char *names[6] = {"mesh", "pattern", "solve", "measures", "done", "failed"};
    for (int ph = 0; ph < 4; ph++) {
        put("c-firmware-phase: ");
        put(names[ph]);
        put(" calls ");
        put_u64(phase_calls[ph]);
        put(" instructions ");
        put_u64(phase_instructions[ph]);
        put(" max ");
        put_u64(phase_max[ph]);
        end_line();
    }
    return 0;
}
