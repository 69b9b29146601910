//! Ground operators and update rules from the reachable instantiations.

use super::cond::{Ctx, EffOut, GCond, dnf};
use super::reach::Instantiation;
use super::{CondEff, DNF_LIMIT, GOp, GroundError};
use crate::hash::Map;
use crate::ir::{GAtom, Task};

impl Ctx<'_> {
    /// One ground operator per precondition disjunct of every instantiation
    /// of an action schema; one ground rule per disjunct and conditional
    /// effect of every instantiation of an update rule.
    pub(super) fn instantiate(
        &self,
        inst_order: Vec<Instantiation>,
        atom_index: &Map<GAtom, u32>,
    ) -> Result<(Vec<GOp>, Vec<CondEff>), GroundError> {
        let task = self.task;
        let mut ops = Vec::new();
        let mut rules = Vec::new();
        for (n, (si, b)) in inst_order.into_iter().enumerate() {
            if n.is_multiple_of(super::DEADLINE_EVERY) {
                self.check_deadline()?;
            }
            let (schema, is_rule) = if si < task.schemas.len() {
                (&task.schemas[si], false)
            } else {
                (&task.rules[si - task.schemas.len()], true)
            };
            let mut binding = b.clone();
            binding.resize(schema.var_names.len().max(schema.params.len()), 0);
            let pre = self.simplify(&schema.pre, &mut binding);
            if matches!(pre, GCond::False) {
                continue;
            }
            let disjuncts = dnf(&pre, atom_index).ok_or_else(|| GroundError::TooDisjunctive {
                what: "precondition",
                name: schema.name.clone(),
                limit: DNF_LIMIT,
            })?;
            if disjuncts.is_empty() {
                continue;
            }
            let mut eo =
                EffOut { add: vec![], del: vec![], cond: vec![], sense: vec![], sense_values: vec![], cost: 0 };
            self.ground_effects(&schema.eff, &mut binding, &GCond::True, atom_index, &mut eo, &schema.name)?;
            add_exclusive_effects(task, atom_index, &mut eo);
            eo.add.sort_unstable();
            eo.add.dedup();
            eo.del.sort_unstable();
            eo.del.dedup();
            for conj in disjuncts {
                let mut pre_pos = Vec::new();
                let mut pre_neg = Vec::new();
                for (a, p) in conj {
                    if p { pre_pos.push(a) } else { pre_neg.push(a) }
                }
                if is_rule {
                    let mut base = CondEff {
                        pos: pre_pos.clone(),
                        neg: pre_neg.clone(),
                        add: eo.add.clone(),
                        del: eo.del.clone(),
                    };
                    if !base.add.is_empty() || !base.del.is_empty() {
                        rules.push(std::mem::take(&mut base));
                    }
                    for ce in &eo.cond {
                        let mut c = ce.clone();
                        c.pos.extend(&pre_pos);
                        c.neg.extend(&pre_neg);
                        rules.push(c);
                    }
                } else {
                    ops.push(GOp {
                        schema: si as u32,
                        args: b[..schema.params.len()].to_vec(),
                        pre_pos,
                        pre_neg,
                        add: eo.add.clone(),
                        del: eo.del.clone(),
                        cond: eo.cond.clone(),
                        sense: eo.sense.clone(),
                        sense_values: eo.sense_values.clone(),
                        cost: if task.use_costs { eo.cost } else { 1 },
                    });
                }
            }
        }
        Ok((ops, rules))
    }
}

fn add_exclusive_effects(task: &Task, index: &Map<GAtom, u32>, eo: &mut EffOut) {
    if task.exclusive.is_empty() {
        return;
    }
    let atom_of: Map<u32, &GAtom> = index.iter().map(|(a, &i)| (i, a)).collect();
    let implied = |id: u32, add: &mut Vec<u32>, del: &mut Vec<u32>| {
        let Some(a) = atom_of.get(&id) else { return };
        for group in &task.exclusive {
            if group.iter().any(|(p, _)| p == *a) {
                for (q, n) in group {
                    if q != *a {
                        if let Some(&qi) = index.get(q) {
                            del.push(qi);
                        }
                        if let Some(&ni) = n.as_ref().and_then(|n| index.get(n)) {
                            add.push(ni);
                        }
                    }
                }
            }
        }
    };
    let (mut add, mut del) = (Vec::new(), Vec::new());
    for &a in &eo.add.clone() {
        implied(a, &mut add, &mut del);
    }
    eo.add.extend(add);
    eo.del.extend(del);
    for ce in &mut eo.cond {
        let (mut add, mut del) = (Vec::new(), Vec::new());
        for &a in &ce.add {
            implied(a, &mut add, &mut del);
        }
        ce.add.extend(add);
        ce.del.extend(del);
    }
}
