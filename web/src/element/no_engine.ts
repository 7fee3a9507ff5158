// The element runs no engine worker (no live mode, no "play in the engine"):
// these stand where the page passes its LiveMode and EnginePlay, and are
// never active, so the shared components take their solver-only paths.

import type { EnginePlay } from '../engine_play';
import type { LiveMode } from '../live';

type LiveUse = 'active' | 'pushing' | 'linkAt' | 'startPush' | 'movePush' | 'endPush' | 'update' | 'enter' | 'exit' | 'frame' | 'scene';

export const noLive: Pick<LiveMode, LiveUse> = {
  active: false,
  pushing: false,
  linkAt: () => null,
  startPush: () => {},
  movePush: () => {},
  endPush: () => {},
  update: () => {},
  enter: () => {},
  exit: () => {},
  frame: () => {},
  scene: () => {
    throw new Error('the element has no live mode');
  },
};

export const noEnginePlay: Pick<EnginePlay, 'clear' | 'play' | 'arms'> = {
  clear: () => {},
  play: () => {},
  arms: () => [],
};
