//! Prescribed motion of wall and dummy particles: the [`WallMotion`] trait and its implementations.

use super::*;

/// Prescribed velocity of wall and dummy particles as a function of time (moving walls, the tool).
pub trait WallMotion<const D: usize>: Sync {
    /// Velocity (m/s) of fixed particle `i` at position `x` (m) and time `t` (s).
    fn velocity(&self, t: f64, i: usize, x: &SVector<f64, D>) -> SVector<f64, D>;
    /// Position (m) at `t + dt` of fixed particle `i`, at `x` at time `t`. The default advances
    /// it with its prescribed velocity, `x + dt u(t, i, x)`; a rigid rotating body (the FSW tool)
    /// overrides it with its exact motion, since the straight-line update drifts off the circle
    /// by a factor `sqrt(1 + (omega dt)^2)` per step.
    fn advance(&self, t: f64, dt: f64, i: usize, x: &SVector<f64, D>) -> SVector<f64, D> {
        x + self.velocity(t, i, x) * dt
    }
    /// `true` when every wall is at rest (lets the step skip the wall update).
    fn is_static(&self) -> bool {
        false
    }
}

/// Writes the prescribed velocity at time `t` (s) of every wall and dummy particle of `p`
/// ([`WallMotion::velocity`], zero for static walls); fluid particles are left alone.
pub fn set_wall_velocities<const D: usize, M: WallMotion<D>>(
    walls: &M,
    t: f64,
    p: &mut Particles<D>,
) {
    let moving = !walls.is_static();
    p.velocity
        .par_iter_mut()
        .zip(p.position.par_iter())
        .zip(p.kind.par_iter())
        .enumerate()
        .filter(|(_, (_, k))| k.is_fixed())
        .for_each(|(i, ((u, x), _))| {
            *u = if moving {
                walls.velocity(t, i, x)
            } else {
                SVector::zeros()
            };
        });
}

/// Walls at rest: zero velocity, positions unchanged.
#[derive(Debug, Clone, Copy, Default)]
pub struct StaticWalls;

impl<const D: usize> WallMotion<D> for StaticWalls {
    fn velocity(&self, _t: f64, _i: usize, _x: &SVector<f64, D>) -> SVector<f64, D> {
        SVector::zeros()
    }
    fn is_static(&self) -> bool {
        true
    }
}

/// Wall motion given by a closure `f(t, i, x) -> u` (s, particle index, m -> m/s).
#[derive(Debug, Clone, Copy)]
pub struct WallVelocity<F>(pub F);

impl<const D: usize, F> WallMotion<D> for WallVelocity<F>
where
    F: Fn(f64, usize, &SVector<f64, D>) -> SVector<f64, D> + Sync,
{
    fn velocity(&self, t: f64, i: usize, x: &SVector<f64, D>) -> SVector<f64, D> {
        (self.0)(t, i, x)
    }
}

/// Walls that keep their place while their surface moves tangentially: the velocity
/// `f(t, i, x) -> u` (s, particle index, m -> m/s) enters the viscous and pressure terms as a
/// wall velocity, but the particles never move (a lid-driven cavity's lid, a cylinder turning in
/// place, a belt). [`WallVelocity`] instead moves the walls with their velocity. The velocity
/// should be tangential to the wall: a normal component pushes fluid through a wall that stays.
///
/// No-slip lies on the first wall layer (the channel validation's convention), so give the
/// first layer the surface's velocity; with `D = 2`, a cylinder of centre `c` turning at
/// `omega` (rad/s) in place is `SlidingWall(|_, _, x| omega * Vector2::new(-(x.y - c.y), x.x - c.x))`.
#[derive(Debug, Clone, Copy)]
pub struct SlidingWall<F>(pub F);

impl<const D: usize, F> WallMotion<D> for SlidingWall<F>
where
    F: Fn(f64, usize, &SVector<f64, D>) -> SVector<f64, D> + Sync,
{
    fn velocity(&self, t: f64, i: usize, x: &SVector<f64, D>) -> SVector<f64, D> {
        (self.0)(t, i, x)
    }
    fn advance(&self, _t: f64, _dt: f64, _i: usize, x: &SVector<f64, D>) -> SVector<f64, D> {
        *x
    }
}
