/* The machine's own 2-thread speed-up, for `bench render --scaling`: each
 * thread runs eight independent chains of dependent single-precision
 * multiply-adds on its registers (no memory, no sharing), so the ratio of
 * the 1-thread to the 2-thread time is what the cores give when nothing in
 * the program limits it.
 *
 *   gcc -O2 -o /tmp/scaling_baseline benchmarks/scaling_baseline.c -lpthread
 *   for r in 1 2 3; do /tmp/scaling_baseline 1; /tmp/scaling_baseline 2; done
 */
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

static const long N = 400000000;

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + t.tv_nsec * 1e-9;
}

static void *work(void *out) {
    float x[8] = {1.0f, 1.1f, 1.2f, 1.3f, 1.4f, 1.5f, 1.6f, 1.7f};
    for (long i = 0; i < N; i++)
        for (int k = 0; k < 8; k++) x[k] = x[k] * 0.999999f + 0.000001f;
    float s = 0.0f;
    for (int k = 0; k < 8; k++) s += x[k];
    *(volatile float *)out = s;
    return NULL;
}

int main(int argc, char **argv) {
    int threads = argc > 1 ? atoi(argv[1]) : 1;
    if (threads < 1 || threads > 64) {
        fprintf(stderr, "usage: %s THREADS (1 to 64)\n", argv[0]);
        return 2;
    }
    pthread_t th[64];
    float out[64];
    double t = now();
    for (int i = 0; i < threads; i++) pthread_create(&th[i], NULL, work, &out[i]);
    for (int i = 0; i < threads; i++) pthread_join(th[i], NULL);
    printf("%d threads: %.3f s\n", threads, now() - t);
    return 0;
}
