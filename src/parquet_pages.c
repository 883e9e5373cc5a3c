// The time-series files' float column chunks in C: each column's data page compressed with Snappy and
// its ColumnChunk metadata, for auv_env/runs/parquet_file.py's ParquetFile.write_group. Python lays
// out what every chunk of a file shares (the Thrift heads and tails, the page header's fixed parts,
// each column's uncompressed page); here each column's page is compressed and the numbers that vary
// (its sizes, its offset) are written into the chunk's metadata in Thrift's compact protocol, so a
// row group of a hundred columns costs one call instead of a hundred Python iterations.
//
// Snappy is written from its format description (https://github.com/google/snappy, file
// format_description.txt): the uncompressed length as a varint, then literals and copies with 1- or
// 2-byte offsets, each 64 KiB fragment of the input compressed on its own (greedy matches of four or
// more bytes found through a hash table; the farther the search has gone without a match, the larger
// its steps, so incompressible data costs little). Any Snappy decoder reads it.
// Exported for ctypes; not part of the plugin interface.

#include <stdint.h>
#include <string.h>

#define HASH_BITS 14
#define FRAGMENT 65536

// the room auv_snappy needs for n bytes of input: the most it writes (32 + n + n / 6), and the 16
// bytes past its end a short literal may touch
#define AUV_SLACK 16
int64_t auv_snappy_bound(int64_t n) { return 32 + n + n / 6 + AUV_SLACK; }

static uint8_t* put_varint(uint8_t* p, uint64_t v) {
  while (v >= 0x80) {
    *p++ = (uint8_t)(v | 0x80);
    v >>= 7;
  }
  *p++ = (uint8_t)v;
  return p;
}

static uint32_t load32(const uint8_t* p) {
  uint32_t v;
  memcpy(&v, p, 4);
  return v;
}

// a literal of len bytes from `from`; `room`: from + 16 is still inside the input (and the output
// has 16 bytes to spare, AUV_SLACK), so a short literal is copied as 16 bytes at once
static uint8_t* literal(uint8_t* op, const uint8_t* from, int64_t len, int room) {
  uint64_t n = (uint64_t)(len - 1);
  if (n < 16 && room) {
    *op++ = (uint8_t)(n << 2);
    memcpy(op, from, 16);
    return op + len;
  }
  if (n < 60) {
    *op++ = (uint8_t)(n << 2);
  } else {  // tag 60 + (bytes - 1), then len - 1 in that many little-endian bytes
    int bytes = n < (1u << 8) ? 1 : n < (1u << 16) ? 2 : n < (1u << 24) ? 3 : 4;
    *op++ = (uint8_t)((59 + bytes) << 2);
    for (int i = 0; i < bytes; i++, n >>= 8) *op++ = (uint8_t)n;
  }
  memcpy(op, from, (size_t)len);
  return op + len;
}

static uint8_t* copy_upto64(uint8_t* op, int offset, int len) {  // 4 <= len <= 64, offset < 65536
  if (len < 12 && offset < 2048) {  // a copy with a 1-byte offset: 3 bits of it in the tag
    *op++ = (uint8_t)(1 | ((len - 4) << 2) | ((offset >> 8) << 5));
    *op++ = (uint8_t)offset;
  } else {  // a copy with a 2-byte offset
    *op++ = (uint8_t)(2 | ((len - 1) << 2));
    *op++ = (uint8_t)offset;
    *op++ = (uint8_t)(offset >> 8);
  }
  return op;
}

static uint8_t* copy(uint8_t* op, int offset, int len) {  // len >= 4
  while (len >= 68) {
    op = copy_upto64(op, offset, 64);
    len -= 64;
  }
  if (len > 64) {  // 65 .. 67: two copies of at least 4 bytes each
    op = copy_upto64(op, offset, 60);
    len -= 60;
  }
  return copy_upto64(op, offset, len);
}

// the end of the bytes from s that equal those from c (c < s), up to end
static const uint8_t* match_end(const uint8_t* s, const uint8_t* c, const uint8_t* end) {
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
  while (end - s >= 8) {  // eight bytes at a time: the first that differs is the lowest set byte
    uint64_t a, b;
    memcpy(&a, s, 8);
    memcpy(&b, c, 8);
    if (a != b) return s + (__builtin_ctzll(a ^ b) >> 3);
    s += 8;
    c += 8;
  }
#endif
  while (s < end && *s == *c) s++, c++;
  return s;
}

static uint32_t hash(uint32_t v, int shift) { return (v * 0x1e35a7bdu) >> shift; }

static uint8_t* fragment(const uint8_t* in, int len, uint8_t* op, uint16_t* table) {
  const uint8_t* end = in + len;
  const uint8_t* lit = in;  // the first byte not yet written
  if (len >= 8) {
    // a table about as long as the fragment, 256 to 2^HASH_BITS entries: cleared per fragment, so
    // that a short page (a 1 s run's column: 800 bytes) costs no clearing of the largest table
    int bits = 8;
    while (bits < HASH_BITS && (1 << bits) < len) bits++;
    int shift = 32 - bits;
    memset(table, 0, sizeof(uint16_t) << bits);
    const uint8_t* ip = in + 1;
    const uint8_t* last = end - 4;  // the last position a 4-byte match can start at
    uint32_t skip = 32;
    while (ip <= last) {
      uint32_t v = load32(ip);
      uint32_t h = hash(v, shift);
      const uint8_t* cand = in + table[h];
      table[h] = (uint16_t)(ip - in);
      if (cand >= ip || load32(cand) != v) {
        ip += skip >> 5;  // the longer without a match, the longer the steps
        skip += skip >> 5;
        continue;
      }
      if (ip > lit) op = literal(op, lit, ip - lit, end - lit >= 16);
      // the match, and as long as the bytes right after a match match again, the next one
      do {
        const uint8_t* s = match_end(ip + 4, cand + 4, end);
        op = copy(op, (int)(ip - cand), (int)(s - ip));
        ip = lit = s;
        if (ip > last) break;
        table[hash(load32(ip - 1), shift)] = (uint16_t)(ip - 1 - in);
        v = load32(ip);
        h = hash(v, shift);
        cand = in + table[h];
        table[h] = (uint16_t)(ip - in);
      } while (cand < ip && load32(cand) == v);
      skip = 32;
      ip++;
    }
  }
  if (lit < end) op = literal(op, lit, end - lit, end - lit >= 16);
  return op;
}

// Compresses n bytes of in into out (room for auv_snappy_bound(n) bytes); returns the bytes written.
int64_t auv_snappy(const uint8_t* in, int64_t n, uint8_t* out) {
  uint16_t table[1 << HASH_BITS];
  uint8_t* op = put_varint(out, (uint64_t)n);
  for (int64_t at = 0; at < n; at += FRAGMENT) {
    int len = (int)(n - at < FRAGMENT ? n - at : FRAGMENT);
    op = fragment(in + at, len, op, table);
  }
  return op - out;
}

static uint8_t* put_zz(uint8_t* p, int64_t v) { return put_varint(p, (uint64_t)v << 1); }

// One row group's float column chunks. Column c's uncompressed page is raw[c * width : (c + 1) * width]
// (its definition levels, then its values); its page goes to pages as page_head, the compressed size
// (a zigzag varint), page_tail and the compressed body; its ColumnChunk to meta as heads[head_at[c] :
// head_at[c + 1]], count, the chunk's uncompressed and compressed sizes and its data page's offset
// (the first page at file offset `offset`), each after its field header, then tails[tail_at[c] :
// tail_at[c + 1]]. out[0]: the bytes written to pages; out[1]: to meta; out[2]: the chunks'
// uncompressed size (as the row group's total_byte_size counts it). Returns 0, or -1 where pages or
// meta lacks the room (nothing to rely on written then).
int auv_parquet_columns(const uint8_t* raw, int ncol, int width, const uint8_t* page_head,
                        int page_head_len, const uint8_t* page_tail, int page_tail_len,
                        const uint8_t* heads, const int32_t* head_at, const uint8_t* count,
                        int count_len, const uint8_t* tails, const int32_t* tail_at, int64_t offset,
                        uint8_t* pages, int64_t pages_cap, uint8_t* meta, int64_t meta_cap,
                        int64_t* out) {
  uint8_t* pp = pages;
  uint8_t* mp = meta;
  int64_t total = 0;
  for (int c = 0; c < ncol; c++) {
    int head_len = head_at[c + 1] - head_at[c];
    int tail_len = tail_at[c + 1] - tail_at[c];
    if ((pages + pages_cap) - pp < page_head_len + 10 + page_tail_len + auv_snappy_bound(width) ||
        (meta + meta_cap) - mp < head_len + count_len + 32 + tail_len)
      return -1;
    // the body first, after room for the header (its compressed size is known once it is written)
    uint8_t* body = pp + page_head_len + 10 + page_tail_len;
    int64_t body_len = auv_snappy(raw + (int64_t)c * width, width, body);
    memcpy(pp, page_head, (size_t)page_head_len);
    uint8_t* p = put_zz(pp + page_head_len, body_len);
    memcpy(p, page_tail, (size_t)page_tail_len);
    p += page_tail_len;
    int64_t header = p - pp;
    memmove(p, body, (size_t)body_len);
    pp = p + body_len;
    int64_t unc = header + width;
    int64_t size = header + body_len;
    memcpy(mp, heads + head_at[c], (size_t)head_len);
    mp += head_len;
    memcpy(mp, count, (size_t)count_len);
    mp += count_len;
    mp = put_zz(mp, unc);  // 6: total_uncompressed_size
    *mp++ = 0x16;
    mp = put_zz(mp, size);  // 7: total_compressed_size
    *mp++ = 0x26;
    mp = put_zz(mp, offset);  // 9: data_page_offset
    memcpy(mp, tails + tail_at[c], (size_t)tail_len);
    mp += tail_len;
    offset += size;
    total += unc;
  }
  out[0] = pp - pages;
  out[1] = mp - meta;
  out[2] = total;
  return 0;
}
