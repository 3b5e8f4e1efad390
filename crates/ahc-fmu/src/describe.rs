//! `modelDescription.xml` (FMI 2.0 §2.2) of a model, from its [`Vars`].

use crate::vars::{Causality, Value, Var, Variability, Vars};
use crate::{Kind, STEP_S};
use std::fmt::Write;

/// The units the variables use, as SI base-unit exponents (kg, m, s, A): the description's
/// `<UnitDefinitions>`.
const UNITS: [(&str, [i32; 4]); 9] = [
    ("m", [0, 1, 0, 0]),
    ("m/s", [0, 1, -1, 0]),
    ("m/s2", [0, 1, -2, 0]),
    ("rad/s", [0, 0, -1, 0]),
    ("A", [0, 0, 0, 1]),
    ("N", [1, 1, -2, 0]),
    ("Pa", [1, -1, -2, 0]),
    ("W", [1, 2, -3, 0]),
    ("s", [0, 0, 1, 0]),
];

/// The model description of `kind` with the variables `vars`.
pub fn model_description(kind: Kind, vars: &Vars) -> String {
    let mut x = String::new();
    let _ = writeln!(x, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        x,
        r#"<fmiModelDescription fmiVersion="2.0" modelName="{}" guid="{}" description="{}" generationTool="ahc-fmu {}" variableNamingConvention="structured" numberOfEventIndicators="0">"#,
        kind.model_name(),
        kind.guid(vars),
        escape(kind.description()),
        env!("CARGO_PKG_VERSION"),
    );
    let _ = writeln!(
        x,
        r#"  <CoSimulation modelIdentifier="{}" canHandleVariableCommunicationStepSize="false" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="false" canSerializeFMUstate="false" providesDirectionalDerivative="false"/>"#,
        kind.identifier()
    );
    x += "  <UnitDefinitions>\n";
    for (name, [kg, m, s, a]) in UNITS {
        let mut base = String::new();
        for (e, n) in [(kg, "kg"), (m, "m"), (s, "s"), (a, "A")] {
            if e != 0 {
                let _ = write!(base, r#" {n}="{e}""#);
            }
        }
        let _ = writeln!(x, r#"    <Unit name="{name}"><BaseUnit{base}/></Unit>"#);
    }
    x += "  </UnitDefinitions>\n";
    let _ = writeln!(
        x,
        r#"  <DefaultExperiment startTime="0" stepSize="{STEP_S}"/>"#
    );
    x += "  <ModelVariables>\n";
    for v in &vars.list {
        scalar(&mut x, v);
    }
    x += "  </ModelVariables>\n  <ModelStructure>\n    <Outputs>\n";
    let outputs: Vec<&Var> = vars
        .list
        .iter()
        .filter(|v| v.causality == Causality::Output)
        .collect();
    for v in &outputs {
        let _ = writeln!(x, r#"      <Unknown index="{}"/>"#, vars.index_of(v));
    }
    x += "    </Outputs>\n    <InitialUnknowns>\n";
    for v in &outputs {
        let _ = writeln!(x, r#"      <Unknown index="{}"/>"#, vars.index_of(v));
    }
    x += "    </InitialUnknowns>\n  </ModelStructure>\n</fmiModelDescription>\n";
    x
}

/// One `<ScalarVariable>`.
fn scalar(x: &mut String, v: &Var) {
    let causality = match v.causality {
        Causality::Parameter => "parameter",
        Causality::Input => "input",
        Causality::Output => "output",
    };
    let variability = match v.variability {
        Variability::Fixed => "fixed",
        Variability::Tunable => "tunable",
        Variability::Discrete => "discrete",
        Variability::Continuous => "continuous",
    };
    let initial = match v.causality {
        Causality::Output => r#" initial="calculated""#,
        _ => "",
    };
    let _ = writeln!(
        x,
        r#"    <ScalarVariable name="{}" valueReference="{}" causality="{causality}" variability="{variability}"{initial} description="{}">"#,
        escape(&v.name),
        v.vr,
        escape(&v.doc)
    );
    // A calculated output has no start (FMI 2.0 §2.2.7).
    let start = match (&v.start, v.causality) {
        (_, Causality::Output) => String::new(),
        (Value::Real(r), _) => format!(r#" start="{}""#, real(*r)),
        (Value::Integer(i), _) => format!(r#" start="{i}""#),
        (Value::Boolean(b), _) => format!(r#" start="{b}""#),
        (Value::String(s), _) => format!(r#" start="{}""#, escape(s)),
    };
    let mut attrs = start;
    if let Some(u) = v.unit {
        let _ = write!(attrs, r#" unit="{u}""#);
    }
    if let Some(m) = v.min {
        let _ = write!(attrs, r#" min="{}""#, real(m));
    }
    if let Some(m) = v.max {
        let _ = write!(attrs, r#" max="{}""#, real(m));
    }
    let t = crate::vars::TYPE_NAMES[v.start.type_index()];
    let _ = writeln!(x, "      <{t}{attrs}/>\n    </ScalarVariable>");
}

/// A real as the shortest text that reads back to the same bits.
fn real(r: f64) -> String {
    format!("{r:e}")
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}
