//! Adding bodies: a dilated convex core with its mass properties.

use glam::{DMat3, DQuat, DVec3};
use krossa_contact::ConvexShape;
use krossa_geometry::MassProperties;

use crate::DemError;

/// Everything needed to add one rigid dilated body (an element or a rigid rock).
#[derive(Clone, Debug, PartialEq)]
pub struct BodyInit {
    /// Core vertices in world coordinates at insertion.
    pub core_vertices_m: Vec<DVec3>,
    /// Faces of the core (vertex loops; coplanar triangles are merged).
    pub faces: Vec<Vec<usize>>,
    /// Dilation radius r (m): the body is core ⊕ sphere(r).
    pub dilation_radius_m: f64,
    /// Mass (kg).
    pub mass_kg: f64,
    /// Centre of mass (world, m).
    pub center_of_mass_m: DVec3,
    /// Principal moments of inertia (kg m²), in the order of `principal_axes`' columns.
    pub principal_inertia_kg_m2: DVec3,
    /// Body frame → world rotation whose columns are the principal axes.
    pub principal_axes: DQuat,
    /// Initial velocity of the centre of mass (m/s).
    pub velocity_m_s: DVec3,
    /// Initial angular velocity (world, rad/s).
    pub angular_velocity_rad_s: DVec3,
}

impl BodyInit {
    /// A body from its core, dilation and the geometry crate's mass properties of the
    /// solid it represents (per unit density), at density `density_kg_m3`, at rest.
    pub fn from_mass_properties(
        core_vertices_m: Vec<DVec3>,
        faces: Vec<Vec<usize>>,
        dilation_radius_m: f64,
        props: &MassProperties,
        density_kg_m3: f64,
    ) -> Self {
        let principal = props.principal();
        let q = principal.orientation();
        let m = principal.moments_per_density_m5 * density_kg_m3;
        Self {
            core_vertices_m,
            faces,
            dilation_radius_m,
            mass_kg: props.mass_kg(density_kg_m3),
            center_of_mass_m: DVec3::new(
                props.centroid_m[0],
                props.centroid_m[1],
                props.centroid_m[2],
            ),
            principal_inertia_kg_m2: DVec3::new(m[0], m[1], m[2]),
            principal_axes: DQuat::from_xyzw(q.i, q.j, q.k, q.w).normalize(),
            velocity_m_s: DVec3::ZERO,
            angular_velocity_rad_s: DVec3::ZERO,
        }
    }

    /// A tetrahedral element from its four corners (world): the core is the tetrahedron
    /// shrunk by r about its incentre (geometry's dilation), mass and inertia are those of
    /// the full tetrahedron (so the dilated elements tile the rock).
    ///
    /// # Errors
    /// [`DemError::Geometry`] when the inradius is not larger than r (or the tet is flat).
    pub fn tetrahedron(
        corners_m: [DVec3; 4],
        dilation_radius_m: f64,
        density_kg_m3: f64,
    ) -> Result<Self, DemError> {
        let p = corners_m.map(|c| [c.x, c.y, c.z]);
        let el = krossa_geometry::dilate_tet(&p, dilation_radius_m, 0)?;
        let props = krossa_geometry::tetrahedron_mass_properties(&p);
        let core = el.core.map(|c| DVec3::new(c[0], c[1], c[2])).to_vec();
        let faces = vec![vec![0, 1, 2], vec![0, 1, 3], vec![0, 2, 3], vec![1, 2, 3]];
        Ok(Self::from_mass_properties(
            core,
            faces,
            dilation_radius_m,
            &props,
            density_kg_m3,
        ))
    }

    /// A rigid convex body whose core is the polyhedron itself (triangulated, outward or
    /// inward), mass properties from geometry's polyhedron integrals. The dilated body is
    /// larger than the polyhedron by r; the mass is the polyhedron's (O(r/size)).
    ///
    /// # Errors
    /// [`DemError::Geometry`] for an open or inconsistent surface.
    pub fn convex_polyhedron(
        vertices_m: Vec<DVec3>,
        triangles: &[[u32; 3]],
        dilation_radius_m: f64,
        density_kg_m3: f64,
    ) -> Result<Self, DemError> {
        let p: Vec<[f64; 3]> = vertices_m.iter().map(|v| [v.x, v.y, v.z]).collect();
        let props = krossa_geometry::polyhedron_mass_properties(&p, triangles)?;
        let faces = triangles
            .iter()
            .map(|t| t.iter().map(|&i| i as usize).collect())
            .collect();
        Ok(Self::from_mass_properties(
            vertices_m,
            faces,
            dilation_radius_m,
            &props,
            density_kg_m3,
        ))
    }

    /// The core in the body frame (origin at the centre of mass, principal axes).
    pub(crate) fn body_shape(&self) -> Result<ConvexShape, DemError> {
        let r = DMat3::from_quat(self.principal_axes).transpose();
        let local: Vec<DVec3> = self
            .core_vertices_m
            .iter()
            .map(|v| r * (*v - self.center_of_mass_m))
            .collect();
        Ok(ConvexShape::new(local, &self.faces)?)
    }
}
