static void print_bytes(@REAL@ x) {
    unsigned char b[sizeof x];
    size_t i;
    memcpy(b, &x, sizeof x);
    for (i = sizeof x; i > 0U; --i) {
        printf("%02x", (unsigned int)b[i - 1U]);
    }
}


#ifdef SECA_PIL_TIME
#define SECA_PIL_QUIET 1
static double seca_pil_now(void) {
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    return (double)now.tv_sec * 1e9 + (double)now.tv_nsec;
}
#endif
#ifdef SECA_PIL_COUNT
#define SECA_PIL_QUIET 1
#endif
#ifndef SECA_PIL_REPEAT
#define SECA_PIL_REPEAT 1
#endif
#ifdef SECA_PIL_COUNT
/* the instructions between the two markers, outside main and the markers, are one step's */
__attribute__((noinline)) void seca_pil_begin(void);
__attribute__((noinline)) void seca_pil_end(void);
__attribute__((noinline)) void seca_pil_begin(void) { __asm__ volatile(""); }
__attribute__((noinline)) void seca_pil_end(void) { __asm__ volatile(""); }
#endif
