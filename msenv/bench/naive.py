"""The seed program's algorithm in plain Python: objects per particle and spring, explicit Euler.

The reference of the physics benchmark. It keeps the seed's data structures (a Particle with
position, velocity, force and mass; a Spring with two particles, rest length, damping and a
type; a Volume with lists of both) and its step: clear forces, apply gravity, drag, springs
and the floor, gather the state derivative, take an Euler step.
"""

from __future__ import annotations

import math

from msenv.physics import Body, PhysicsParams


class Particle:
    """One mass: position, velocity and force as 3-lists, and its mass."""

    __slots__ = ("position", "velocity", "force", "mass")

    def __init__(self, position, mass):
        self.position = list(position)
        self.velocity = [0.0, 0.0, 0.0]
        self.force = [0.0, 0.0, 0.0]
        self.mass = mass


class Spring:
    """Two particles, a rest length, a damping coefficient and a spring type."""

    __slots__ = ("a", "b", "rest_length", "damping", "spring_type")

    def __init__(self, a, b, damping, spring_type):
        self.a, self.b = a, b
        self.rest_length = math.dist(a.position, b.position)
        self.damping = damping
        self.spring_type = spring_type


class Volume:
    """The seed's volume: lists of particles and springs, and the three spring constants."""

    def __init__(self, body: Body, params: PhysicsParams):
        self.params = params
        self.particles = [Particle(p, params.mass) for p in body.positions.tolist()]
        self.springs = [Spring(self.particles[i], self.particles[j], params.damping, t)
                        for (i, j), t in zip(body.springs.tolist(), body.spring_types.tolist())]
        self.constants = list(params.stiffness)

    def apply_forces(self):
        p = self.params
        for particle in self.particles:
            f, v = particle.force, particle.velocity
            f[0] = -p.drag * v[0]
            f[1] = -particle.mass * p.gravity - p.drag * v[1]
            f[2] = -p.drag * v[2]
        for spring in self.springs:
            a, b = spring.a, spring.b
            d = [a.position[c] - b.position[c] for c in range(3)]
            length = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
            u = [d[c] / length for c in range(3)]
            closing = sum((a.velocity[c] - b.velocity[c]) * u[c] for c in range(3))
            magnitude = (self.constants[spring.spring_type] * (length - spring.rest_length)
                         + spring.damping * closing)
            for c in range(3):
                a.force[c] -= magnitude * u[c]
                b.force[c] += magnitude * u[c]
        for particle in self.particles:
            y = particle.position[1]
            if y < 0.0:
                vx, vy, vz = particle.velocity
                normal = max(0.0, -p.floor_stiffness * y - p.floor_damping * vy)
                slip = p.friction * normal / math.sqrt(vx * vx + vz * vz + p.friction_velocity**2)
                particle.force[0] -= slip * vx
                particle.force[1] += normal
                particle.force[2] -= slip * vz

    def state(self):
        """The state vector: positions and velocities of all particles (Witkin 1997)."""
        out = []
        for particle in self.particles:
            out.extend(particle.position)
            out.extend(particle.velocity)
        return out

    def derivative(self):
        """d(state)/dt: velocities and accelerations."""
        self.apply_forces()
        out = []
        for particle in self.particles:
            out.extend(particle.velocity)
            out.extend(f / particle.mass for f in particle.force)
        return out

    def set_state(self, state):
        for n, particle in enumerate(self.particles):
            particle.position = state[6 * n:6 * n + 3]
            particle.velocity = state[6 * n + 3:6 * n + 6]

    def euler_step(self, dt):
        """One explicit Euler step of the whole state vector."""
        state = self.state()
        derivative = self.derivative()
        self.set_state([s + dt * d for s, d in zip(state, derivative)])
