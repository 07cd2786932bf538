//! What a plugin or a system needs of the scene it is added to: another plugin, a resource, or
//! to be added after another plugin. Each declares its needs ([`Plugin::requires`],
//! [`System::requires`]); [`Simulation::start`] checks them all before the first step and
//! refuses a scene that lacks one with [`SimError::Requirement`], naming both, instead of
//! panicking later on a missing resource.
//!
//! The order in which plugins are added matters only where a requirement says so
//! ([`Requirement::After`]): within a stage, systems run in the order they were added.
//!
//! [`Plugin::requires`]: crate::simulation::Plugin::requires
//! [`System::requires`]: crate::schedule::System::requires
//! [`Simulation::start`]: crate::simulation::Simulation::start
//! [`SimError::Requirement`]: crate::error::SimError::Requirement

use crate::resources::Resources;

/// One thing a plugin or system needs.
#[derive(Clone, Copy, Debug)]
pub enum Requirement {
    /// A plugin of this name ([`Plugin::name`](crate::simulation::Plugin::name)), added in
    /// any order.
    Plugin(&'static str),
    /// A plugin of this name added before: its systems then run first within a stage.
    After(&'static str),
    /// A resource, present when the run starts (another plugin's `build` inserts it).
    Resource {
        /// What it is, for the message.
        what: &'static str,
        present: fn(&Resources) -> bool,
    },
}

impl Requirement {
    /// A resource of type T, described by `what` (the type and where it comes from).
    pub fn resource<T: std::any::Any + Send + Sync>(what: &'static str) -> Self {
        Requirement::Resource {
            what,
            present: |res| res.contains::<T>(),
        }
    }
}

/// A requirement as recorded when its owner was added.
#[derive(Clone, Debug)]
pub(crate) struct Declared {
    /// Who needs it: "plugin `fluid`", "system `summation_density`".
    pub(crate) who: String,
    pub(crate) needs: Requirement,
    /// How many plugins had been added before the owner (for `After`).
    pub(crate) plugins_before: usize,
}

impl Declared {
    /// What is missing, or None if the scene meets the requirement.
    pub(crate) fn unmet(&self, plugins: &[String], res: &Resources) -> Option<String> {
        let added = |name: &str, among: &[String]| among.iter().any(|p| p == name);
        match self.needs {
            Requirement::Plugin(name) => (!added(name, plugins))
                .then(|| format!("the plugin `{name}`, which the scene does not add")),
            Requirement::After(name) if !added(name, plugins) => Some(format!(
                "the plugin `{name}` (added before it), which the scene does not add"
            )),
            Requirement::After(name) => {
                (!added(name, &plugins[..self.plugins_before])).then(|| {
                    format!(
                    "to be added after the plugin `{name}` (systems of one stage run in the order \
                     they are added): add it later"
                )
                })
            }
            Requirement::Resource { what, present } => {
                (!present(res)).then(|| format!("{what}, which the scene does not provide"))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::prelude::*;

    /// A plugin of a name that needs what it is given.
    struct Needs(&'static str, Vec<Requirement>);

    impl Plugin for Needs {
        fn name(&self) -> &str {
            self.0
        }
        fn build(&self, _sim: &mut Simulation) -> SimResult<()> {
            Ok(())
        }
        fn requires(&self) -> Vec<Requirement> {
            self.1.clone()
        }
    }

    fn started(plugins: &[Needs]) -> SimResult<()> {
        let mut sim = Simulation::new();
        for p in plugins {
            sim.add_plugin(p)?;
        }
        sim.start()
    }

    #[test]
    fn a_missing_plugin_is_named_with_its_dependant() {
        let err = started(&[Needs("fluid", vec![Requirement::Plugin("neighbours")])]).unwrap_err();
        assert_eq!(
            err.to_string(),
            "plugin `fluid` needs the plugin `neighbours`, which the scene does not add"
        );
        // In either order.
        for order in [["fluid", "neighbours"], ["neighbours", "fluid"]] {
            let plugins = order.map(|name| {
                let needs = if name == "fluid" {
                    vec![Requirement::Plugin("neighbours")]
                } else {
                    vec![]
                };
                Needs(name, needs)
            });
            started(&plugins).unwrap();
        }
    }

    #[test]
    fn an_order_is_kept_where_one_is_required() {
        let surface = || Needs("surface", vec![Requirement::After("fluid")]);
        started(&[Needs("fluid", vec![]), surface()]).unwrap();
        let err = started(&[surface(), Needs("fluid", vec![])]).unwrap_err();
        assert!(
            err.to_string()
                .starts_with("plugin `surface` needs to be added after the plugin `fluid`"),
            "{err}"
        );
        let err = started(&[surface()]).unwrap_err();
        assert!(err.to_string().contains("does not add"), "{err}");
    }

    #[test]
    fn a_system_names_a_missing_resource() {
        struct Param;
        struct UsesParam;
        impl System for UsesParam {
            fn name(&self) -> &str {
                "uses_param"
            }
            fn requires(&self) -> Vec<Requirement> {
                vec![Requirement::resource::<Param>("the resource `Param`")]
            }
            fn run(&mut self, _world: &mut World, res: &mut Resources) -> SimResult<()> {
                res.expect::<Param>();
                Ok(())
            }
        }
        let mut sim = Simulation::new();
        sim.add_system(Stage::Forces, UsesParam);
        sim.clock_mut().dt = 1.0;
        let err = sim.step().unwrap_err();
        assert_eq!(
            err.to_string(),
            "system `uses_param` needs the resource `Param`, which the scene does not provide"
        );
        sim.resources.insert(Param);
        sim.step().unwrap();
    }
}
