/* A noisy neighbour for bench/yade/contention.sh: streams a copy between two
 * arrays of MB megabytes each (default 512, far beyond any cache) until it is
 * killed, so that the other core sees the memory-bandwidth and cache pressure
 * of another tenant. Prints the bandwidth it achieved every ~5 s to stderr.
 *
 *   cc -O2 -o hog hog.c && ./hog [MB]
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static double now(void) {
	struct timespec t;
	clock_gettime(CLOCK_MONOTONIC, &t);
	return t.tv_sec + 1e-9 * t.tv_nsec;
}

int main(int argc, char **argv) {
	size_t mb = argc > 1 ? strtoul(argv[1], NULL, 10) : 512;
	size_t n = mb * (1u << 20) / sizeof(double);
	double *a = malloc(n * sizeof(double)), *b = malloc(n * sizeof(double));
	if (!a || !b) {
		fprintf(stderr, "hog: cannot allocate 2 x %zu MB\n", mb);
		return 1;
	}
	for (size_t k = 0; k < n; k++) a[k] = (double)k;
	double t0 = now(), bytes = 0.0;
	for (;;) {
		memcpy(b, a, n * sizeof(double));
		memcpy(a, b, n * sizeof(double));
		bytes += 4.0 * n * sizeof(double); /* two reads, two writes */
		double t = now();
		if (t - t0 > 5.0) {
			fprintf(stderr, "hog: %.1f GB/s\n", bytes / (t - t0) / 1e9);
			t0 = t;
			bytes = 0.0;
		}
	}
}
