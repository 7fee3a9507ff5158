// The wasm package on the main thread of a page with <spacetime-demo>
// elements: loaded once from beside the module, however many elements
// there are, for the presets, validation and inverse kinematics they share.

import init from '../../pkg/spacetime.js';
import { normalise, presets as packagePresets } from '../problem';
import { DEFAULT_SOLVER, type Preset } from '../types';
import type { PageState } from '../url';

export interface Package {
  presets: Preset[];
  /** A fresh copy of the state attributes fall back on: the page's default. */
  defaults(): PageState;
}

let loading: Promise<Package> | null = null;

export function loadPackage(): Promise<Package> {
  loading ??= init({ module_or_path: new URL('./spacetime_bg.wasm', import.meta.url) }).then(() => {
    const presets = packagePresets();
    const seed = presets.find((p) => p.name === 'seed')!.problem;
    return { presets, defaults: () => ({ preset: 'seed', solver: DEFAULT_SOLVER, problem: normalise(seed), embed: false, camera: 'follow' }) };
  });
  return loading;
}
