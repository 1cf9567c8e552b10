// Navigation paths (client/path.h; docs/client.md): a CSV of thesis viewpoints, one per line,
// `# ` comments, time_s, vx, vy, vz and optionally a look-at in the same units.

import { vec3 } from './geometry.js';

// Parses a path file's text; throws Error naming the file and line.
export function parse_path(text, name = 'path') {
  const points = [];
  let last_time = -1;
  const lines = text.split('\n');
  for (let number = 1; number <= lines.length; ++number) {
    const line = lines[number - 1].replace(/\r$/, '');
    const trimmed = line.trim();
    if (trimmed === '' || trimmed.startsWith('#')) continue;
    const where = `${name}:${number}: `;
    const fields = line.split(',');
    if (fields.length !== 4 && fields.length !== 7) {
      throw new Error(`${where}expected 4 fields (time_s, vx, vy, vz) or 7 (and look-at x, y, z), found ${fields.length}`);
    }
    const values = fields.map((s) => {
      const v = Number(s.trim());
      if (s.trim() === '' || !Number.isFinite(v)) throw new Error(`${where}'${s.trim()}' is not a number`);
      return v;
    });
    const point = { time_s: values[0], view: vec3(values[1], values[2], values[3]), look_at: null };
    if (values.length === 7) point.look_at = vec3(values[4], values[5], values[6]);
    if (point.time_s < last_time) throw new Error(`${where}time goes backwards`);
    if (point.view.z <= -1) throw new Error(`${where}Vz must be greater than -1 (in front of the focal plane)`);
    last_time = point.time_s;
    points.push(point);
  }
  if (points.length === 0) throw new Error(`${name}: the path has no points`);
  return { name, points };
}

// The paths the server serves beside the page (configs/paths/ at /paths/NAME.csv).
export const kServedPaths = ['thesis', 'orbit', 'pan', 'zoom', 'random'];

// Fetches /paths/NAME.csv (or any URL ending in .csv) and parses it.
export async function fetch_path(name_or_url) {
  const url = name_or_url.endsWith('.csv') ? name_or_url : `paths/${name_or_url}.csv`;
  const response = await fetch(url);
  if (!response.ok) throw new Error(`path ${url}: HTTP ${response.status}`);
  const name = url.replace(/^.*\//, '').replace(/\.csv$/, '');
  return parse_path(await response.text(), name);
}
