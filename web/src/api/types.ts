// The API's JSON shapes as the dashboard reads them (fleetd/api/schemas.py is the source of truth;
// GET /openapi.json has every field).  World frame: ENU metres, x east, y north.

export interface Point { x_m: number; y_m: number }
export interface Pose extends Point { yaw_rad: number }

export interface Robot {
  robot_id: string;
  online: boolean;
  role: string | null;               // leader, follower
  pose: Pose | null;
  v_mps: number | null;
  automaton: string | null;          // the robot's S13 state
  at_slot: boolean | null;
  halt: string | null;               // none, or why it holds itself (station_lost, estop, ...)
  slot_error_m: number | null;
  slot: Point | null;                // its formation slot (while re-forming, the one it re-forms to)
  battery_v?: number | null;         // the drive's main battery, where the driver measures it
  battery_pct?: number | null;
  fault?: string | null;             // its driver's fault now ("" none)
  benched?: string | null;           // the fault that took it out of the group (null: in the group)
  rejoin_asked?: boolean;            // the operator asked it back; waiting for its driver
  driver?: string | null;            // sim, mavlink, parts
  agent_version?: string | null;     // the fleetd version its agent runs
  version_status?: string;           // same, differs (a warning), incompatible (refused), unknown
  incompatible?: string | null;      // why its build is refused
  stamp_s: number | null;
  marker_id: number | null;
}

export interface Mission {
  state: string;                     // the coordinator's state: initial, reform, keep_formation, stop
  goals: Point[];
  current_goal_index: number;
  goals_reached: number;
  route: Point[];
  formation: string;
  planner: string;
}

export interface Drone {
  link: string;                      // connected, lost, ...
  mode: string | null;
  armed: boolean | null;
  landed: boolean | null;
  position: Pose | null;
  alt_m: number | null;
  battery_pct: number | null;
  behaviour: string;
  phase: string;                     // waiting_for_vehicle, taking_off, flying, returning, landing, failed
  progress: string;                  // what it waits for or does, with the vehicle's own words
  last_error: string;
}

export interface StationEvent {
  seq: number;
  stamp_s: number;
  kind: string;
  level: string;                     // info or warning
  summary: string;
  data: Record<string, unknown>;
}

export interface Fleet {
  fleet: string;
  station_version?: string;
  clock_s: number;
  coordinator_state: string;
  bounds_m: [number, number, number, number];   // the area the station plans in
  robots: Robot[];
  collisions: number;
  mission: Mission;
  drone: Drone | null;
  formation_targets?: Record<string, Point>;
}

export interface StreamFrame extends Fleet { events: StationEvent[] }

export interface Session { user: string; role: string; expires_s: number | null; auth: boolean }

export interface FormationShape {
  name: string;
  description: string;
  width_m: number;
  configurations: number;            // Pólya: distinct configurations up to the shape's symmetry
}

export interface Formations { current: string; auto: boolean; shapes: FormationShape[] }

export interface MapMeta {
  available: boolean;
  growing: boolean;
  not_growing_because: string | null;
  version: number;
  mosaic: { width_px: number; height_px: number; res_m: number; extent_m: [number, number, number, number] } | null;
  occupancy: { res_m: number; x0_m: number; y0_m: number; width: number; height: number } | null;
}

export interface Obstacle { id: number; polygon_m: [number, number][]; area_m2: number }
