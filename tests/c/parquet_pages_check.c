// Runs src/parquet_pages.c's Snappy and column chunks on random inputs in buffers of their exact
// sizes, built with AddressSanitizer and UndefinedBehaviorSanitizer (tests/test_parquet_pages_c.py):
// a read or write past a buffer, or undefined behaviour, aborts it. Prints "ok" at the end.
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
int64_t auv_snappy_bound(int64_t n);
int64_t auv_snappy(const uint8_t* in, int64_t n, uint8_t* out);
int auv_parquet_columns(const uint8_t* raw, int ncol, int width, const uint8_t* page_head, int page_head_len, const uint8_t* page_tail, int page_tail_len, const uint8_t* heads, const int32_t* head_at, const uint8_t* count, int count_len, const uint8_t* tails, const int32_t* tail_at, int64_t offset, uint8_t* pages, int64_t pages_cap, uint8_t* meta, int64_t meta_cap, int64_t* out);
int main(void) {
  srand(1);
  for (int iter = 0; iter < 3000; iter++) {
    int64_t n = (iter < 300) ? iter : rand() % 200000;
    uint8_t* in = malloc(n ? n : 1);  // exact size: ASan catches reads past it
    int mode = rand() % 4;
    for (int64_t i = 0; i < n; i++) in[i] = mode == 0 ? rand() : mode == 1 ? 0 : mode == 2 ? (uint8_t)(i % 7) : (uint8_t)(rand() % 3);
    int64_t cap = auv_snappy_bound(n);
    uint8_t* out = malloc(cap);
    int64_t k = auv_snappy(in, n, out);
    if (k > cap - 16) { printf("too long: n=%ld k=%ld cap=%ld\n", (long)n, (long)k, (long)cap); return 1; }
    free(in); free(out);
  }
  // the columns: exact capacities as parquet_file.py computes them
  for (int iter = 0; iter < 200; iter++) {
    int ncol = 1 + rand() % 130, width = 6 + rand() % 20000;
    uint8_t* raw = malloc((size_t)ncol * width);
    for (int64_t i = 0; i < (int64_t)ncol * width; i++) raw[i] = rand() % 4;
    uint8_t ph[5] = {1, 2, 3, 4, 5}, pt[9] = {0}, cnt[3] = {7, 7, 7};
    int32_t* hat = malloc(sizeof(int32_t) * (ncol + 1)); int32_t* tat = malloc(sizeof(int32_t) * (ncol + 1));
    hat[0] = tat[0] = 0;
    for (int c = 0; c < ncol; c++) { hat[c + 1] = hat[c] + 20 + c % 5; tat[c + 1] = tat[c] + 11 + c % 3; }
    uint8_t* heads = calloc(hat[ncol] ? hat[ncol] : 1, 1); uint8_t* tails = calloc(tat[ncol] ? tat[ncol] : 1, 1);
    int64_t cap = (int64_t)ncol * (5 + 9 + 10 + auv_snappy_bound(width));
    int64_t room = hat[ncol] + tat[ncol] + (int64_t)ncol * (3 + 32);
    uint8_t* pages = malloc(cap); uint8_t* meta = malloc(room); int64_t o[3];
    if (auv_parquet_columns(raw, ncol, width, ph, 5, pt, 9, heads, hat, cnt, 3, tails, tat, 4, pages, cap, meta, room, o)) { printf("refused\n"); return 1; }
    free(raw); free(hat); free(tat); free(heads); free(tails); free(pages); free(meta);
  }
  printf("ok\n");
  return 0;
}
