//! A model's variables, described once: the model description's `<ScalarVariable>`s, the value
//! references the C functions take, which calls may set each, and the values an instance holds.
//!
//! Value references are per type and dense (the n-th `Real` is reference n), so that an
//! instance's values are four plain vectors indexed by reference.

/// FMI 2.0 §2.2.7 `causality` (the kinds these models use).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    Parameter,
    Input,
    Output,
}

/// FMI 2.0 §2.2.7 `variability`: `Fixed` parameters are set before initialisation only,
/// `Tunable` ones also between steps (for the controller: a retune, admitted as the task admits one).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variability {
    Fixed,
    Tunable,
    Discrete,
    Continuous,
}

/// A variable's type and its start value (outputs: the value before the first computation,
/// not written to the description, where FMI forbids a start for a calculated output).
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    String(String),
}

impl Value {
    /// The type's index in [`Values`] and its element name in the description.
    pub fn type_index(&self) -> usize {
        match self {
            Value::Real(_) => 0,
            Value::Integer(_) => 1,
            Value::Boolean(_) => 2,
            Value::String(_) => 3,
        }
    }
}

/// The four FMI 2.0 types by [`Value::type_index`].
pub const TYPE_NAMES: [&str; 4] = ["Real", "Integer", "Boolean", "String"];

/// One scalar variable.
#[derive(Debug, Clone, PartialEq)]
pub struct Var {
    pub name: String,
    /// Its value reference, within its type.
    pub vr: u32,
    pub causality: Causality,
    pub variability: Variability,
    pub start: Value,
    /// SI unit of a `Real` (`None`: dimensionless, or a unit that depends on the loop, given in `doc`).
    pub unit: Option<&'static str>,
    /// The domain of a `Real` parameter (inclusive; the task's own check may be stricter, e.g. > 0).
    pub min: Option<f64>,
    pub max: Option<f64>,
    pub doc: String,
}

/// A model's variables in the order of its description.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Vars {
    pub list: Vec<Var>,
    /// Per type, the index in `list` of each value reference.
    by_vr: [Vec<usize>; 4],
}

impl Vars {
    /// Adds a variable; returns its value reference.
    pub fn add(
        &mut self,
        name: impl Into<String>,
        causality: Causality,
        variability: Variability,
        start: Value,
        doc: impl Into<String>,
    ) -> u32 {
        let t = start.type_index();
        let vr = self.by_vr[t].len() as u32;
        self.by_vr[t].push(self.list.len());
        self.list.push(Var {
            name: name.into(),
            vr,
            causality,
            variability,
            start,
            unit: None,
            min: None,
            max: None,
            doc: doc.into(),
        });
        vr
    }

    /// A continuous `Real` input or output in `unit`; returns its value reference.
    pub fn real(
        &mut self,
        name: &str,
        causality: Causality,
        unit: Option<&'static str>,
        doc: &str,
    ) -> u32 {
        let vr = self.add(
            name,
            causality,
            Variability::Continuous,
            Value::Real(0.0),
            doc,
        );
        self.last_mut().unit = unit;
        vr
    }

    /// A fixed parameter of the type of `start`; returns its value reference.
    pub fn parameter(&mut self, name: &str, start: Value, doc: &str) -> u32 {
        self.add(name, Causality::Parameter, Variability::Fixed, start, doc)
    }

    /// A discrete Boolean input or output; returns its value reference.
    pub fn flag(&mut self, name: &str, causality: Causality, start: bool, doc: &str) -> u32 {
        self.add(
            name,
            causality,
            Variability::Discrete,
            Value::Boolean(start),
            doc,
        )
    }

    /// The variable added last (to give it a unit or a domain).
    pub fn last_mut(&mut self) -> &mut Var {
        let n = self.list.len();
        &mut self.list[n - 1]
    }

    /// The variable of type `t` (a [`Value::type_index`]) with reference `vr`.
    pub fn get(&self, t: usize, vr: u32) -> Option<&Var> {
        let i = *self.by_vr.get(t)?.get(vr as usize)?;
        self.list.get(i)
    }

    /// The variable named `name`.
    pub fn named(&self, name: &str) -> Option<&Var> {
        self.list.iter().find(|v| v.name == name)
    }

    /// The 1-based index of a variable in the description (`<Unknown index=…>`).
    pub fn index_of(&self, v: &Var) -> usize {
        self.by_vr[v.start.type_index()][v.vr as usize] + 1
    }
}

/// An instance's values, by type and value reference, and which parameters the importer set.
#[derive(Debug, Clone, PartialEq)]
pub struct Values {
    pub real: Vec<f64>,
    pub integer: Vec<i32>,
    pub boolean: Vec<bool>,
    pub string: Vec<String>,
    /// Reals set by the importer before initialisation (a parameter not set keeps the value of
    /// the file its model loads).
    pub real_set: Vec<bool>,
}

impl Values {
    /// Every variable at its start value.
    pub fn start(vars: &Vars) -> Self {
        let mut v = Self {
            real: Vec::new(),
            integer: Vec::new(),
            boolean: Vec::new(),
            string: Vec::new(),
            real_set: Vec::new(),
        };
        for var in &vars.list {
            match &var.start {
                Value::Real(x) => v.real.push(*x),
                Value::Integer(x) => v.integer.push(*x),
                Value::Boolean(x) => v.boolean.push(*x),
                Value::String(x) => v.string.push(x.clone()),
            }
        }
        v.real_set = vec![false; v.real.len()];
        v
    }
}
