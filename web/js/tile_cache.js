// The on-demand client's cache of decoded tiles (client/tile_cache.h): least recently used out
// first, capacity in bytes of decoded pixels, the tiles of the frame being built never evicted
// (the cache overflows instead). Its tiles live in the renderer's atlas (renderer.js's
// TileAtlas): a cached tile is an atlas slot that the page table points to. Counts hits, misses
// and how prefetched tiles fared, as the C++ cache does.

export class TileCache {
  // atlas: the TileAtlas holding the pixels; grid: the dataset's TileGrid.
  constructor(atlas, grid, capacity_bytes) {
    this.atlas = atlas;
    this.grid = grid;
    this.capacity = capacity_bytes;
    this.bytes = 0;
    this.frame = 0;
    this.entries = new Map();  // key -> entry; iteration order is least recently used first
    this.counters = { hits: 0, misses: 0, prefetched: 0, prefetch_used: 0, prefetch_wasted: 0 };
  }

  key(camera, tile) { return camera * this.grid.count() + tile; }

  // Starts a frame: tiles touched from now on are kept until the next frame starts.
  begin_frame() { ++this.frame; }

  // A demanded tile: { hit, was_prefetched }; a hit marks it most recently used.
  demand(camera, tile) {
    const key = this.key(camera, tile);
    const e = this.entries.get(key);
    if (!e) {
      ++this.counters.misses;
      return { hit: false, was_prefetched: false };
    }
    this.entries.delete(key);
    this.entries.set(key, e);
    e.frame = this.frame;
    ++this.counters.hits;
    let was_prefetched = false;
    if (e.prefetched_unused) {
      e.prefetched_unused = false;
      was_prefetched = true;
      ++this.counters.prefetch_used;
    }
    return { hit: true, was_prefetched };
  }

  contains(camera, tile) { return this.entries.has(this.key(camera, tile)); }

  // A demanded tile whose prefetch request is still in flight: awaited, and counted as used.
  count_late_prefetch() {
    ++this.counters.prefetched;
    ++this.counters.prefetch_used;
  }

  evict_for(incoming) {
    for (const [key, e] of this.entries) {
      if (this.bytes + incoming <= this.capacity) break;
      if (e.frame === this.frame) continue;  // the current frame reads it
      if (e.prefetched_unused) ++this.counters.prefetch_wasted;
      this.bytes -= e.bytes;
      this.atlas.release(Math.floor(key / this.grid.count()), key % this.grid.count());
      this.entries.delete(key);
    }
  }

  // Stores a decoded tile: `source` is raw RGB8 rows (Uint8Array) or an ImageBitmap of the
  // tile's rect. A prefetch and a demand that crossed keep the first.
  insert(camera, tile, source, prefetched) {
    const key = this.key(camera, tile);
    if (this.entries.has(key)) return;
    const rect = this.grid.rect(tile);
    const bytes = rect.width * rect.height * 3;
    this.evict_for(bytes);
    this.atlas.store(camera, tile, rect, source);
    this.entries.set(key, { bytes, frame: prefetched ? 0 : this.frame, prefetched_unused: prefetched });
    this.bytes += bytes;
    if (prefetched) ++this.counters.prefetched;
  }

  // Prefetched tiles never demanded count as wasted when the cache goes.
  finish() {
    for (const e of this.entries.values()) {
      if (e.prefetched_unused) {
        ++this.counters.prefetch_wasted;
        e.prefetched_unused = false;
      }
    }
  }
}
