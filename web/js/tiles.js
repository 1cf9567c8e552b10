// Images cut into square tiles, numbered row by row from the top left, the right and bottom ones
// smaller when the size does not divide the image (render/tiles.h).

export class TileGrid {
  constructor(image_width, image_height, tile_size) {
    if (!(tile_size >= 1)) throw new Error('tile size must be at least 1');
    this.image_width = image_width;
    this.image_height = image_height;
    this.tile_size = tile_size;
    this.tiles_x = Math.ceil(image_width / tile_size);
    this.tiles_y = Math.ceil(image_height / tile_size);
  }
  count() { return this.tiles_x * this.tiles_y; }
  tile_at(x, y) { return Math.floor(y / this.tile_size) * this.tiles_x + Math.floor(x / this.tile_size); }
  rect(tile) {
    const x = (tile % this.tiles_x) * this.tile_size;
    const y = Math.floor(tile / this.tiles_x) * this.tile_size;
    return { x, y, width: Math.min(this.tile_size, this.image_width - x), height: Math.min(this.tile_size, this.image_height - y) };
  }
}

// METADATA's tiles as stored: one tile covering each image when untiled (convert::tile_grid_of).
export function tile_grid_of(metadata) {
  const whole = Math.max(metadata.image_width, metadata.image_height);
  return new TileGrid(metadata.image_width, metadata.image_height, metadata.tile_size > 0 ? metadata.tile_size : whole);
}
