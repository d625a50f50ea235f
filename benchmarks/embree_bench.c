/* Traces the ray batches `quasar bench rays --dump-rays` writes with Intel
 * Embree 3 (Debian's libembree-dev), over the triangles
 * `--dump-triangles` writes, so that both libraries answer exactly the same
 * queries. Prints JSON: build time (1 and N build threads) and the best of
 * REPEAT passes in Mrays/s for each batch, on 1 and on THREADS threads,
 * with the number of rays that hit; and, for reference, one thread tracing
 * the batch in packets of 16 consecutive rays (`rtcIntersect16`), the API a
 * wavefront renderer uses.
 *
 *   cc -O2 -o embree_bench embree_bench.c -lembree3 -lpthread
 *   ./embree_bench TRIANGLES RAYS [THREADS [REPEAT]]
 *
 * RAYS is the incoherent batch (closest hit); RAYS.primary (closest hit),
 * RAYS.shadow (occlusion) and RAYS.bounce (closest hit) are read too when
 * present. Records are
 * little-endian float32 `ox oy oz dx dy dz tmin tmax`. */

#include <embree3/rtcore.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

typedef struct { float o[3], d[3], tmin, tmax; } Ray;

static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

static void *read_file(const char *path, size_t *size) {
  FILE *f = fopen(path, "rb");
  if (!f) return NULL;
  fseek(f, 0, SEEK_END);
  long n = ftell(f);
  fseek(f, 0, SEEK_SET);
  /* 16 spare bytes: Embree reads vertex buffers in 16-byte loads. */
  char *buf = calloc(1, (size_t)n + 16);
  if (fread(buf, 1, (size_t)n, f) != (size_t)n) {
    fclose(f);
    free(buf);
    return NULL;
  }
  fclose(f);
  *size = (size_t)n;
  return buf;
}

static RTCScene build(RTCDevice dev, float *verts, unsigned *idx, size_t ntri) {
  RTCGeometry g = rtcNewGeometry(dev, RTC_GEOMETRY_TYPE_TRIANGLE);
  rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, verts, 0,
                             3 * sizeof(float), 3 * ntri);
  rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, idx, 0,
                             3 * sizeof(unsigned), ntri);
  rtcCommitGeometry(g);
  RTCScene s = rtcNewScene(dev);
  rtcAttachGeometry(s, g);
  rtcReleaseGeometry(g);
  rtcCommitScene(s);
  return s;
}

typedef struct {
  RTCScene scene;
  const Ray *rays;
  size_t n;
  int occlusion;
  int packet; /* 1: rtcIntersect16/rtcOccluded16 on 16 consecutive rays */
  atomic_size_t next;
  atomic_size_t hits;
} Job;

/* Rays [start, end) in packets of 16 (the last one masked), as a wavefront
 * renderer such as Mitsuba 3's llvm variants hands them to Embree. */
static size_t trace_packets(const Job *job, struct RTCIntersectContext *ctx, size_t start,
                            size_t end) {
  size_t hits = 0;
  for (size_t i = start; i < end; i += 16) {
    int valid[16] __attribute__((aligned(64)));
    struct RTCRayHit16 rh __attribute__((aligned(64)));
    memset(&rh, 0, sizeof rh);
    for (int k = 0; k < 16; k++) {
      valid[k] = i + k < end ? -1 : 0;
      const Ray *r = &job->rays[i + k < end ? i + k : i];
      rh.ray.org_x[k] = r->o[0];
      rh.ray.org_y[k] = r->o[1];
      rh.ray.org_z[k] = r->o[2];
      rh.ray.dir_x[k] = r->d[0];
      rh.ray.dir_y[k] = r->d[1];
      rh.ray.dir_z[k] = r->d[2];
      rh.ray.tnear[k] = r->tmin;
      rh.ray.tfar[k] = r->tmax;
      rh.ray.mask[k] = 0xffffffffu;
      rh.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
    }
    if (job->occlusion) {
      rtcOccluded16(valid, job->scene, ctx, &rh.ray);
      for (int k = 0; k < 16; k++) hits += valid[k] && rh.ray.tfar[k] < 0.0f;
    } else {
      rtcIntersect16(valid, job->scene, ctx, &rh);
      for (int k = 0; k < 16; k++) hits += valid[k] && rh.hit.geomID[k] != RTC_INVALID_GEOMETRY_ID;
    }
  }
  return hits;
}

static void *worker(void *arg) {
  Job *job = arg;
  struct RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  size_t hits = 0;
  for (;;) {
    size_t start = atomic_fetch_add(&job->next, 1024);
    if (start >= job->n) break;
    size_t end = start + 1024 < job->n ? start + 1024 : job->n;
    if (job->packet) {
      hits += trace_packets(job, &ctx, start, end);
      continue;
    }
    for (size_t i = start; i < end; i++) {
      const Ray *r = &job->rays[i];
      if (job->occlusion) {
        struct RTCRay ray = {r->o[0], r->o[1], r->o[2], r->tmin, r->d[0], r->d[1], r->d[2],
                             0.0f, r->tmax, 0xffffffffu, 0, 0};
        rtcOccluded1(job->scene, &ctx, &ray);
        hits += ray.tfar < 0.0f; /* tfar = -inf marks a blocked ray */
      } else {
        struct RTCRayHit rh;
        memset(&rh, 0, sizeof rh);
        rh.ray.org_x = r->o[0];
        rh.ray.org_y = r->o[1];
        rh.ray.org_z = r->o[2];
        rh.ray.dir_x = r->d[0];
        rh.ray.dir_y = r->d[1];
        rh.ray.dir_z = r->d[2];
        rh.ray.tnear = r->tmin;
        rh.ray.tfar = r->tmax;
        rh.ray.mask = 0xffffffffu;
        rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
        rtcIntersect1(job->scene, &ctx, &rh);
        hits += rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
      }
    }
  }
  atomic_fetch_add(&job->hits, hits);
  return NULL;
}

/* Best-of-repeat Mrays/s; *hits gets the hit count. */
static double trace(RTCScene s, const Ray *rays, size_t n, int occlusion, int packet,
                    int threads, int repeat, size_t *hits) {
  double best = 1e30;
  for (int k = 0; k < repeat; k++) {
    Job job = {s, rays, n, occlusion, packet, 0, 0};
    pthread_t t[64];
    double t0 = now();
    for (int i = 1; i < threads; i++) pthread_create(&t[i], NULL, worker, &job);
    worker(&job);
    for (int i = 1; i < threads; i++) pthread_join(t[i], NULL);
    double dt = now() - t0;
    if (dt < best) best = dt;
    *hits = job.hits;
  }
  return n / best / 1e6;
}

int main(int argc, char **argv) {
  if (argc < 3) {
    fprintf(stderr, "usage: %s TRIANGLES RAYS [THREADS [REPEAT]]\n", argv[0]);
    return 2;
  }
  int threads = argc > 3 ? atoi(argv[3]) : 2;
  int repeat = argc > 4 ? atoi(argv[4]) : 3;
  if (threads < 1 || threads > 64 || repeat < 1) {
    fprintf(stderr, "THREADS must be 1..64, REPEAT at least 1\n");
    return 2;
  }
  size_t vbytes;
  float *verts = read_file(argv[1], &vbytes);
  if (!verts || vbytes % 36) {
    fprintf(stderr, "%s: cannot read whole triangles\n", argv[1]);
    return 2;
  }
  size_t ntri = vbytes / 36;
  unsigned *idx = malloc(3 * ntri * sizeof(unsigned));
  for (size_t i = 0; i < 3 * ntri; i++) idx[i] = (unsigned)i;

  /* Build times: the fastest of 3, with 1 build thread and with THREADS. */
  double build_ms[2] = {1e30, 1e30};
  RTCScene scene = NULL;
  RTCDevice dev = NULL;
  for (int b = 0; b < 2; b++) {
    char cfg[32];
    snprintf(cfg, sizeof cfg, "threads=%d", b == 0 ? 1 : threads);
    if (dev) rtcReleaseDevice(dev);
    dev = rtcNewDevice(cfg);
    for (int k = 0; k < 3; k++) {
      if (scene) rtcReleaseScene(scene);
      double t0 = now();
      scene = build(dev, verts, idx, ntri);
      double ms = (now() - t0) * 1e3;
      if (ms < build_ms[b]) build_ms[b] = ms;
    }
  }

  const char *names[4] = {"incoherent", "primary", "shadow", "bounce"};
  const char *suffix[4] = {"", ".primary", ".shadow", ".bounce"};
  printf("{\n  \"triangles\": %zu,\n  \"build_ms_1t\": %.3f,\n  \"build_ms\": %.3f,\n"
         "  \"threads\": %d,\n  \"version\": \"%d.%d.%d\",\n  \"mrays_per_s\": {",
         ntri, build_ms[0], build_ms[1], threads, RTC_VERSION_MAJOR, RTC_VERSION_MINOR,
         RTC_VERSION_PATCH);
  char hits_json[512] = "";
  int first = 1;
  for (int b = 0; b < 4; b++) {
    char path[4096];
    snprintf(path, sizeof path, "%s%s", argv[2], suffix[b]);
    size_t rbytes;
    Ray *rays = read_file(path, &rbytes);
    if (!rays) continue;
    size_t n = rbytes / sizeof(Ray), h1 = 0, hn = 0;
    int occ = b == 2;
    double one = trace(scene, rays, n, occ, 0, 1, repeat, &h1);
    double many = trace(scene, rays, n, occ, 0, threads, repeat, &hn);
    size_t hp = 0;
    double packet = trace(scene, rays, n, occ, 1, 1, repeat, &hp);
    if (hp != h1) fprintf(stderr, "%s: packets hit %zu rays, single rays %zu\n", names[b], hp, h1);
    printf("%s\n    \"%s\": %.4f,\n    \"%s_1t\": %.4f,\n    \"%s_packet16_1t\": %.4f",
           first ? "" : ",", names[b], many, names[b], one, names[b], packet);
    char buf[128];
    snprintf(buf, sizeof buf, "%s\n    \"%s\": {\"rays\": %zu, \"hits\": %zu}",
             first ? "" : ",", names[b], n, h1);
    strncat(hits_json, buf, sizeof hits_json - strlen(hits_json) - 1);
    first = 0;
    free(rays);
  }
  printf("\n  },\n  \"hits\": {%s\n  }\n}\n", hits_json);
  rtcReleaseScene(scene);
  rtcReleaseDevice(dev);
  return 0;
}
