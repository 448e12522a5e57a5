//! CohFrictMat-equivalent material and the pair parameters Ip2_CohFrictMat_CohFrictMat_CohFrictPhys
//! derives from two of them (docs/model.md 3.1).

/// A sphere material with YADE's CohFrictMat meaning of each field.
///
/// With the `serde` feature this is also the schema of a case file's material (field names as
/// in the case file, the friction angle in degrees there) and of the material the YADE script
/// reads (written with YADE's attribute names, so that the script passes them on as they are:
/// `CohFrictMat(**m)`). The defaults of both are YADE's, from `Default` below.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct CohFrictMaterial {
    /// The name cases refer to it by (YADE's `Material.label`).
    #[cfg_attr(feature = "serde", serde(rename(serialize = "label", deserialize = "name")))]
    pub label: String,
    /// Pa (YADE: `young`); with the radius it gives kn (kn = E r for equal materials).
    pub young: f64,
    /// YADE: `poisson`, used directly as the ratio ks/kn (docs/model.md 3.1): not a Poisson ratio.
    pub poisson: f64,
    /// Degrees in a case file (`friction_angle_deg`), radians here (YADE: `frictionAngle`).
    #[cfg_attr(
        feature = "serde",
        serde(
            rename(serialize = "frictionAngle", deserialize = "friction_angle_deg"),
            deserialize_with = "serde_defaults::degrees"
        )
    )]
    pub friction_angle: f64,
    /// kg/m^3 (YADE: `density`).
    pub density: f64,
    /// Pa (YADE: `normalCohesion`, T); times min(R)^2 gives the normal adhesion force.
    #[cfg_attr(
        feature = "serde",
        serde(rename(serialize = "normalCohesion"), default = "serde_defaults::normal_cohesion")
    )]
    pub normal_cohesion: f64,
    /// Pa (YADE: `shearCohesion`, C); times min(R)^2 gives the shear adhesion force.
    #[cfg_attr(
        feature = "serde",
        serde(rename(serialize = "shearCohesion"), default = "serde_defaults::shear_cohesion")
    )]
    pub shear_cohesion: f64,
    /// YADE: `isCohesive` (false: contacts of this material never bond).
    #[cfg_attr(feature = "serde", serde(rename(serialize = "isCohesive"), default = "serde_defaults::is_cohesive"))]
    pub is_cohesive: bool,
    /// YADE: `fragile` (true: a bond breaks at its strength; false: plastic, up to unpMax).
    #[cfg_attr(feature = "serde", serde(default = "serde_defaults::fragile"))]
    pub fragile: bool,
    /// YADE: `momentRotationLaw` (bending and twisting moments on bonds).
    #[cfg_attr(
        feature = "serde",
        serde(rename(serialize = "momentRotationLaw"), default = "serde_defaults::moment_rotation_law")
    )]
    pub moment_rotation_law: bool,
    /// YADE: `alphaKr`, the rolling stiffness over ks r1 r2.
    #[cfg_attr(feature = "serde", serde(rename(serialize = "alphaKr"), default = "serde_defaults::alpha_kr"))]
    pub alpha_kr: f64,
    /// YADE: `alphaKtw`, the twisting stiffness over ks r1 r2.
    #[cfg_attr(feature = "serde", serde(rename(serialize = "alphaKtw"), default = "serde_defaults::alpha_ktw"))]
    pub alpha_ktw: f64,
    /// YADE: `etaRoll`, the rolling strength over the radius (negative: unlimited).
    #[cfg_attr(feature = "serde", serde(rename(serialize = "etaRoll"), default = "serde_defaults::eta_roll"))]
    pub eta_roll: f64,
    /// YADE: `etaTwist`, the twisting strength over the radius (negative: unlimited).
    #[cfg_attr(feature = "serde", serde(rename(serialize = "etaTwist"), default = "serde_defaults::eta_twist"))]
    pub eta_twist: f64,
}

impl Default for CohFrictMaterial {
    /// YADE's defaults, including the cohesion of -1 that is *not* "no cohesion" (docs/model.md, trap 2).
    fn default() -> Self {
        CohFrictMaterial {
            label: String::new(),
            young: 1e9,
            poisson: 0.25,
            friction_angle: 0.5,
            density: 1000.0,
            normal_cohesion: -1.0,
            shear_cohesion: -1.0,
            is_cohesive: true,
            fragile: true,
            moment_rotation_law: false,
            alpha_kr: 2.0,
            alpha_ktw: 2.0,
            eta_roll: -1.0,
            eta_twist: -1.0,
        }
    }
}

/// The case file's defaults for the fields it may leave out: `Default`'s, read from there.
#[cfg(feature = "serde")]
mod serde_defaults {
    use super::CohFrictMaterial;

    fn d() -> CohFrictMaterial {
        CohFrictMaterial::default()
    }
    pub fn normal_cohesion() -> f64 {
        d().normal_cohesion
    }
    pub fn shear_cohesion() -> f64 {
        d().shear_cohesion
    }
    pub fn is_cohesive() -> bool {
        d().is_cohesive
    }
    pub fn fragile() -> bool {
        d().fragile
    }
    pub fn moment_rotation_law() -> bool {
        d().moment_rotation_law
    }
    pub fn alpha_kr() -> f64 {
        d().alpha_kr
    }
    pub fn alpha_ktw() -> f64 {
        d().alpha_ktw
    }
    pub fn eta_roll() -> f64 {
        d().eta_roll
    }
    pub fn eta_twist() -> f64 {
        d().eta_twist
    }

    /// A case file gives the friction angle in degrees; converted once here, so that both
    /// engines get the same double.
    pub fn degrees<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        <f64 as serde::Deserialize>::deserialize(d).map(f64::to_radians)
    }
}

/// Parameters fixed when a contact's physics is created; never updated afterwards.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairStiffness {
    pub kn: f64,
    pub ks: f64,
    pub kr: f64,
    pub ktw: f64,
    pub tan_friction: f64,
    pub max_roll_pl: f64,
    pub max_twist_pl: f64,
    pub moment_rotation_law: bool,
}

fn harmonic_or_zero(a: f64, b: f64) -> f64 {
    if a != 0.0 && b != 0.0 {
        2.0 * a * b / (a + b)
    } else {
        0.0
    }
}

impl PairStiffness {
    /// `ra`, `rb`: radii of body 1 and body 2. Evaluation order as YADE's (left to right).
    pub fn combine(a: &CohFrictMaterial, ra: f64, b: &CohFrictMaterial, rb: f64) -> Self {
        let (ea, eb) = (a.young, b.young);
        let kn = 2.0 * ea * ra * eb * rb / (ea * ra + eb * rb);
        let (nua, nub) = (a.poisson, b.poisson);
        let ks = if nua != 0.0 && nub != 0.0 {
            2.0 * ea * ra * nua * eb * rb * nub / (ea * ra * nua + eb * rb * nub)
        } else {
            0.0
        };
        let akr = harmonic_or_zero(a.alpha_kr, b.alpha_kr);
        let aktw = harmonic_or_zero(a.alpha_ktw, b.alpha_ktw);
        PairStiffness {
            kn,
            ks,
            kr: ra * rb * ks * akr,
            ktw: ra * rb * ks * aktw,
            tan_friction: a.friction_angle.min(b.friction_angle).tan(),
            max_roll_pl: (a.eta_roll * ra).min(b.eta_roll * rb),
            max_twist_pl: (a.eta_twist * ra).min(b.eta_twist * rb),
            moment_rotation_law: a.moment_rotation_law && b.moment_rotation_law,
        }
    }
}

/// What making a contact cohesive sets (docs/model.md 3.2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairCohesion {
    pub normal_adhesion: f64,
    pub shear_adhesion: f64,
    pub fragile: bool,
}

impl PairCohesion {
    pub fn combine(a: &CohFrictMaterial, ra: f64, b: &CohFrictMaterial, rb: f64) -> Self {
        let rmin = rb.min(ra);
        let r2 = rmin * rmin;
        PairCohesion {
            normal_adhesion: a.normal_cohesion.min(b.normal_cohesion) * r2,
            shear_adhesion: a.shear_cohesion.min(b.shear_cohesion) * r2,
            fragile: a.fragile || b.fragile,
        }
    }
}

/// The physics of one initial bond when it is set, not derived from the two materials: as a
/// script sets `i.phys` after `createInteraction`. The bond is then cohesive at once.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct BondPhysics {
    pub kn: f64,
    pub ks: f64,
    pub tan_friction: f64,
    pub normal_adhesion: f64,
    pub shear_adhesion: f64,
    pub fragile: bool,
}

impl BondPhysics {
    /// What Ip2 would give a bond between these materials at radii `ra` and `rb` (docs/model.md 3.1,
    /// 3.2): for a bond whose radii are not the spheres' contact radii (a specimen whose contact
    /// radii were shrunk keeps its bonds' nominal stiffness and strength).
    pub fn from_materials(a: &CohFrictMaterial, ra: f64, b: &CohFrictMaterial, rb: f64) -> Self {
        let k = PairStiffness::combine(a, ra, b, rb);
        let c = PairCohesion::combine(a, ra, b, rb);
        BondPhysics {
            kn: k.kn,
            ks: k.ks,
            tan_friction: k.tan_friction,
            normal_adhesion: c.normal_adhesion,
            shear_adhesion: c.shear_adhesion,
            fragile: c.fragile,
        }
    }
}

/// Bond parameters of one pair of phases, the paper's E_c, nu_c, friction angle, C and T. They
/// cannot come from YADE's averaging of two materials, so each bond's physics is computed here
/// and set on it (`BondPhysics`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairParameters {
    pub young: f64,
    /// The ratio ks/kn.
    pub poisson: f64,
    pub friction_angle_deg: f64,
    /// C: shear adhesion = C min(r)^2.
    pub cohesion: f64,
    /// T: normal adhesion = T min(r)^2.
    pub tension: f64,
}

impl PairParameters {
    /// The bond between spheres of radii `ra` and `rb`: kn = E 2 Ra Rb / (Ra + Rb) (the
    /// paper's eq. 3), ks = nu kn, normal adhesion T min(R)^2, shear adhesion C min(R)^2.
    pub fn bond_physics(&self, ra: f64, rb: f64, fragile: bool) -> BondPhysics {
        let kn = self.young * (2.0 * ra * rb / (ra + rb));
        let rmin = ra.min(rb);
        BondPhysics {
            kn,
            ks: self.poisson * kn,
            tan_friction: self.friction_angle_deg.to_radians().tan(),
            normal_adhesion: self.tension * rmin * rmin,
            shear_adhesion: self.cohesion * rmin * rmin,
            fragile,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p01_materials() -> (CohFrictMaterial, CohFrictMaterial) {
        let m1 = CohFrictMaterial {
            label: "m1".into(),
            young: 3e7,
            poisson: 0.3,
            friction_angle: 30f64.to_radians(),
            density: 2600.0,
            normal_cohesion: 1e5,
            shear_cohesion: 2e5,
            alpha_kr: 2.0,
            alpha_ktw: 1.0,
            eta_roll: 0.1,
            eta_twist: 0.2,
            moment_rotation_law: true,
            fragile: true,
            is_cohesive: true,
        };
        let m2 = CohFrictMaterial {
            label: "m2".into(),
            young: 5e7,
            poisson: 0.2,
            friction_angle: 20f64.to_radians(),
            density: 2000.0,
            normal_cohesion: 3e5,
            shear_cohesion: 1e5,
            alpha_kr: 4.0,
            alpha_ktw: 3.0,
            eta_roll: 0.3,
            eta_twist: 0.05,
            moment_rotation_law: true,
            fragile: false,
            is_cohesive: true,
        };
        (m1, m2)
    }

    #[test]
    fn spec_p01_b_pair_parameters() {
        let (m1, m2) = p01_materials();
        let k = PairStiffness::combine(&m1, 0.01, &m2, 0.015);
        assert_eq!(k.kn, 428571.4285714286);
        assert_eq!(k.ks, 112500.0);
        assert_eq!(k.kr, 45.0);
        assert_eq!(k.ktw, 25.3125);
        assert_eq!(k.tan_friction, 0.36397023426620234);
        assert_eq!(k.max_roll_pl, 0.001);
        assert_eq!(k.max_twist_pl, 0.00075);
        assert!(k.moment_rotation_law);
        let c = PairCohesion::combine(&m1, 0.01, &m2, 0.015);
        assert_eq!(c.normal_adhesion, 10.0);
        assert_eq!(c.shear_adhesion, 10.0);
        assert!(c.fragile);
    }

    #[test]
    fn spec_p01_f_defaults_give_negative_adhesion() {
        let (mut m1, mut m2) = p01_materials();
        for m in [&mut m1, &mut m2] {
            m.normal_cohesion = -1.0;
            m.shear_cohesion = -1.0;
            m.alpha_kr = 2.0;
            m.alpha_ktw = 2.0;
            m.eta_roll = -1.0;
            m.eta_twist = -1.0;
        }
        let k = PairStiffness::combine(&m1, 0.01, &m2, 0.015);
        assert_eq!(k.kr, 33.75);
        assert_eq!(k.ktw, 33.75);
        assert_eq!(k.max_roll_pl, -0.015);
        let c = PairCohesion::combine(&m1, 0.01, &m2, 0.015);
        assert_eq!(c.normal_adhesion, -0.0001);
        assert_eq!(c.shear_adhesion, -0.0001);
    }

    #[test]
    fn spec_p01_g_zero_poisson_zeroes_shear_and_moment_stiffness() {
        let (m1, mut m2) = p01_materials();
        m2.poisson = 0.0;
        m2.alpha_kr = 0.0;
        let k = PairStiffness::combine(&m1, 0.01, &m2, 0.015);
        assert_eq!((k.ks, k.kr, k.ktw), (0.0, 0.0, 0.0));
        // Both alphas zero (a harmonic mean of two zeros would be 0/0), shear stiffness not.
        let (mut m1, mut m2) = p01_materials();
        for m in [&mut m1, &mut m2] {
            (m.alpha_kr, m.alpha_ktw) = (0.0, 0.0);
        }
        let k = PairStiffness::combine(&m1, 0.01, &m2, 0.015);
        assert!(k.ks > 0.0);
        assert_eq!((k.kr, k.ktw), (0.0, 0.0));
    }

    #[test]
    fn spec_p01_e_fragile_is_or_of_materials() {
        let (mut m1, mut m2) = p01_materials();
        m1.fragile = false;
        m2.fragile = false;
        m1.moment_rotation_law = false;
        assert!(!PairCohesion::combine(&m1, 0.01, &m2, 0.015).fragile);
        assert!(!PairStiffness::combine(&m1, 0.01, &m2, 0.015).moment_rotation_law);
    }
}
